# Every test_*.cpp here goes into one doctest executable for the module.
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
if(_src)
  vifault_test(sim SOURCES ${_src} DEPS vifault::sim vifault_test_main)
  target_include_directories(test_sim PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(test_sim PRIVATE VIFAULT_RIGS_DIR="${PROJECT_SOURCE_DIR}/rigs")
  # The CLI tests run the built binary.
  if(TARGET vifault)
    target_compile_definitions(test_sim PRIVATE VIFAULT_BIN="$<TARGET_FILE:vifault>")
    add_dependencies(test_sim vifault)
  endif()
endif()
