#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest/doctest.h>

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

int main(int argc, char** argv) {
#ifdef VIFAULT_TEST_ASAN
  pin_mesa_drivers();
#endif
  doctest::Context ctx(argc, argv);
  return ctx.run();
}
