#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest/doctest.h>

#include <cstdlib>
#include <iostream>
#include <string>

#include "test_util.hpp"

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define VIFAULT_TEST_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define VIFAULT_TEST_ASAN 1
#endif

#ifdef VIFAULT_TEST_ASAN
#include <dlfcn.h>

#include <filesystem>

namespace {
// Under LeakSanitizer: Mesa's EGL loader dlcloses its DRI driver (eglTerminate, exit) before
// the leak check runs, so the driver's allocations kept until exit show up as leaks from
// "<unknown module>" that no suppression can name. Loading the software drivers once with
// RTLD_NODELETE keeps them mapped, so their frames stay symbolized and tests/lsan.supp applies
// (swrast_dri); our own code is never suppressed.
void pin_mesa_drivers() {
  std::error_code ec;
  for (const auto& lib : std::filesystem::directory_iterator("/usr/lib", ec)) {
    const auto dri = lib.path() / "dri";
    for (const char* name : {"swrast_dri.so", "kms_swrast_dri.so"}) {
      const auto p = dri / name;
      if (std::filesystem::exists(p, ec)) dlopen(p.c_str(), RTLD_LAZY | RTLD_LOCAL | RTLD_NODELETE);
    }
  }
}
}  // namespace
#endif

namespace {
// Counts the test cases that ran, so that an entry whose filter matches nothing fails instead
// of passing with nothing run.
int g_cases_run = 0;
struct CaseCounter : doctest::IReporter {
  explicit CaseCounter(const doctest::ContextOptions&) {}
  void report_query(const doctest::QueryData&) override {}
  void test_run_start() override {}
  void test_run_end(const doctest::TestRunStats&) override {}
  void test_case_start(const doctest::TestCaseData&) override { ++g_cases_run; }
  void test_case_reenter(const doctest::TestCaseData&) override {}
  void test_case_end(const doctest::CurrentTestCaseStats&) override {}
  void test_case_exception(const doctest::TestCaseException&) override {}
  void subcase_start(const doctest::SubcaseSignature&) override {}
  void subcase_end() override {}
  void log_assert(const doctest::AssertData&) override {}
  void log_message(const doctest::MessageData&) override {}
  void test_case_skipped(const doctest::TestCaseData&) override {}
};
}  // namespace
DOCTEST_REGISTER_LISTENER("vifault_case_counter", 1, CaseCounter);

int main(int argc, char** argv) {
#ifdef VIFAULT_TEST_ASAN
  pin_mesa_drivers();
#endif
  doctest::Context ctx(argc, argv);
  const int rc = ctx.run();
  if (rc != 0 || ctx.shouldExit()) return rc;
  if (g_cases_run == 0) {
    std::cout << "vifault-test: no test case matched the filters\n";
    return 1;
  }
  const int skipped = vifault::test::skipped_cases();
  if (skipped == 0) return rc;
  const char* no_skip = std::getenv("VIFAULT_TEST_NO_SKIP");
  if (no_skip && std::string(no_skip) == "1") {
    std::cout << "vifault-test: " << skipped
              << " case(s) skipped with VIFAULT_TEST_NO_SKIP=1: a skip is a failure here\n";
    return 1;
  }
  return 77;  // CTest: SKIP_RETURN_CODE
}
