# Every bench/bench_<name>.cpp is its own benchmark executable `bench_<name>`, linked with the
# whole project and Google Benchmark (it may define its own main or use benchmark_main).
find_package(benchmark REQUIRED)
file(GLOB _benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${_benches})
  get_filename_component(n ${src} NAME_WE)
  add_executable(${n} ${src})
  target_link_libraries(${n} PRIVATE vifault::app benchmark::benchmark)
  target_compile_definitions(${n} PRIVATE VIFAULT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                        VIFAULT_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
  vifault_setup_target(${n})
endforeach()
