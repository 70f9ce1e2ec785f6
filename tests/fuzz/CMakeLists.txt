# libFuzzer harnesses for every parser of external input (see docs/inputs.md). Built only with
# clang; scripts/fuzz.sh configures a separate build folder (build-fuzz) whose libraries are
# instrumented with -fsanitize=fuzzer-no-link,address,undefined and runs each harness.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES Clang)
  return()
endif()

set(_fuzz_flags -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer
                -fno-sanitize-recover=undefined)
add_custom_target(fuzz_all)

function(vifault_fuzzer name)
  cmake_parse_arguments(A "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(fuzz_${name} fuzz_${name}.cpp ${A_SOURCES})
  target_link_libraries(fuzz_${name} PRIVATE ${A_DEPS})
  target_compile_options(fuzz_${name} PRIVATE ${_fuzz_flags} -g)
  target_link_options(fuzz_${name} PRIVATE ${_fuzz_flags})
  add_dependencies(fuzz_all fuzz_${name})
endfunction()

foreach(h imu_csv groundtruth_csv tum camera_yaml imu_yaml png kalibr_rig)
  vifault_fuzzer(${h} DEPS vifault::core)
endforeach()
vifault_fuzzer(fault_plan DEPS vifault::faults)
vifault_fuzzer(eval_options DEPS vifault::metrics)
vifault_fuzzer(fault_log DEPS vifault::metrics)
vifault_fuzzer(simulate_config DEPS vifault::sim)
# The campaign parser alone (app/src/campaign_spec.cpp, campaign_random.cpp, util.cpp and progress.cpp need
# only core, the fault plans, CLI11 and the version header), so the harness does not pull in the renderer
# and the VIO.
vifault_fuzzer(campaign SOURCES ${PROJECT_SOURCE_DIR}/app/src/campaign_spec.cpp ${PROJECT_SOURCE_DIR}/app/src/util.cpp
                       ${PROJECT_SOURCE_DIR}/app/src/campaign_random.cpp
                       ${PROJECT_SOURCE_DIR}/app/progress.cpp ${PROJECT_SOURCE_DIR}/app/src/estimator_spec.cpp
               DEPS vifault::core vifault::faults CLI11::CLI11 Threads::Threads)
target_include_directories(fuzz_campaign PRIVATE ${PROJECT_SOURCE_DIR}/app/include
                                                 ${PROJECT_BINARY_DIR}/app/gen)
target_compile_definitions(fuzz_campaign PRIVATE VIFAULT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Estimator files (app::parse_estimator), with the same few sources.
vifault_fuzzer(estimator SOURCES ${PROJECT_SOURCE_DIR}/app/src/estimator_spec.cpp
               DEPS vifault::core)
target_include_directories(fuzz_estimator PRIVATE ${PROJECT_SOURCE_DIR}/app/include)
target_compile_definitions(fuzz_estimator PRIVATE VIFAULT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
vifault_fuzzer(detections DEPS vifault::metrics)
vifault_fuzzer(scene DEPS vifault::render)
# Harnesses over a small simulated EuRoC folder (fuzz_sequence_util.hpp).
vifault_fuzzer(camera_csv DEPS vifault::sim)
vifault_fuzzer(vifault_json DEPS vifault::sim)
# The app library whole: the --vio config and an estimator's trajectory.
if(TARGET vifault::app)
  vifault_fuzzer(vio_config DEPS vifault::app)
  vifault_fuzzer(estimator_output DEPS vifault::app vifault::sim)
endif()
vifault_fuzzer(frame_store DEPS vifault::sim)
