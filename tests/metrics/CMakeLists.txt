# Every test_*.cpp here goes into one doctest executable for the module.
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
if(_src)
  vifault_test(metrics SOURCES ${_src} DEPS vifault::metrics vifault::app vifault_test_main)
  target_include_directories(test_metrics PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  # evo's own numbers and their inputs (tests/data/evo/README.md).
  target_compile_definitions(test_metrics
                             PRIVATE VIFAULT_EVO_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data/evo")
  # The CLI tests run the built binary.
  if(TARGET vifault)
    target_compile_definitions(test_metrics PRIVATE VIFAULT_BIN="$<TARGET_FILE:vifault>")
    add_dependencies(test_metrics vifault)
  endif()
endif()
