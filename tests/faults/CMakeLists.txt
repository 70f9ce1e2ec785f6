# Every test_*.cpp here goes into one doctest executable for the module.
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
if(_src)
  vifault_test(faults SOURCES ${_src} DEPS vifault::faults vifault_test_main opencv::imgcodecs opencv::imgproc)
  target_include_directories(test_faults PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  # The CLI tests run the built binary (exit status 2 for bad plans).
  target_compile_definitions(test_faults PRIVATE VIFAULT_EXE="$<TARGET_FILE:vifault>")
  add_dependencies(test_faults vifault)
endif()
