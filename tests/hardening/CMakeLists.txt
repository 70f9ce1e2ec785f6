# Hardening: every external input of the vifault binary, malformed on purpose (see docs/inputs.md).
# The read-only and full-disk cases have their own entries: they skip where they cannot run
# (the read-only case as root without setpriv or a user "nobody"; the tmpfs case when not root).
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
vifault_test(hardening SOURCES ${_src} DEPS vifault::app vifault_test_main opencv::imgcodecs TIMEOUT 900
             SEPARATE "read_only=hardening: read-only output folder*"
                      "full_disk=hardening: full file system*")
target_include_directories(test_hardening PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(test_hardening PRIVATE VIFAULT_EXE="$<TARGET_FILE:vifault>")
add_dependencies(test_hardening vifault)
