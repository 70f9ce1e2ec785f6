#pragma once
// Output helpers of the commands beyond core's write_text_file / AtomicOutputDir.
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace vifault::app {

/// Writes several files that make one output (e.g. `eval --out` and `--series`): each goes to
/// a temporary sibling "<file>.tmp<pid>" first, and only when every one is complete are they
/// renamed into place, so that a failure (a full disk, a file-size limit, a folder that cannot
/// be written) leaves none of the targets written or touched and no temporary file behind.
/// Throws RuntimeFailure "FILE: write failed: <reason>" (or "cannot open for writing: ...").
void write_text_files(const std::vector<std::pair<std::filesystem::path, std::string>>& files);

}  // namespace vifault::app
