file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
# Cases that may skip (a tool missing, not root) or that start daemons get entries of their own.
vifault_test(app SOURCES ${_src} DEPS vifault::app vifault_test_main TIMEOUT 900
             SEPARATE "report=slow: the report page renders*"
                      "main_job=slow: make demo's paper campaign*"
                      "demo_video=slow: vifault demo on the demo_video*"
                      "detection_rendered=slow: detection and mitigation per fault type*"
                      "scaleout_parallel=slow: scale-out: GNU parallel*"
                      "scaleout_slurm=slow: scale-out: a Slurm job array*")
target_include_directories(test_app PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(test_app PRIVATE VIFAULT_EXE="$<TARGET_FILE:vifault>"
                           VIFAULT_RIGS_DIR="${PROJECT_SOURCE_DIR}/rigs")
add_dependencies(test_app vifault)
# The scale-out entries take about a minute; a hung daemon or shard should not hold CTest longer.
foreach(_t app.scaleout_parallel app.scaleout_slurm)
  if(TEST ${_t})
    set_tests_properties(${_t} PROPERTIES TIMEOUT 300)
  endif()
endforeach()
