#pragma once
// Error types. Library code throws at I/O and config boundaries; the CLI maps InputError to
// exit status 2 and RuntimeFailure to exit status 1.
#include <stdexcept>
#include <string>

namespace vifault {

/// Bad input: a malformed file, config key or argument. Message names file/line/key and what
/// would be valid. The CLI exits with status 2.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A failure at run time that is not the user's input (GL context, disk full, ...). Exit 1.
struct RuntimeFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Exit statuses of the CLI.
constexpr int kExitRuntimeFailure = 1;
constexpr int kExitInputError = 2;
/// The run is complete but the estimator gave no estimate or failed (an external one crashed,
/// hung, wrote nothing or garbage; ours never initialized): its status is in metrics.json.
constexpr int kExitEstimatorFailed = 3;

}  // namespace vifault
