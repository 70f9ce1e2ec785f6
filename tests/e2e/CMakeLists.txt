# End-to-end tests: `vifault run` on sequences with images (box_room.hpp stand-in renderer).
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
vifault_test(e2e SOURCES ${_src} DEPS vifault::app vifault_test_main TIMEOUT 900
             SEPARATE "main_default=slow: the rendered 60 s default through vifault run*"
                      "rig_rendered=slow: the shipped fisheye rigs rendered 20 s*"
                      "rig_timeshift=slow: a rig's camera-IMU time shift*")
target_include_directories(test_e2e PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(test_e2e PRIVATE VIFAULT_EXE="$<TARGET_FILE:vifault>"
  VIFAULT_PLANS_DIR="${PROJECT_SOURCE_DIR}/plans" VIFAULT_RIGS_DIR="${PROJECT_SOURCE_DIR}/rigs")
add_dependencies(test_e2e vifault)

# Writes a box-room image sequence (for measurements beyond the test suite).
add_executable(e2e_box_sequence box_sequence_tool.cpp)
target_link_libraries(e2e_box_sequence PRIVATE vifault::app)
target_include_directories(e2e_box_sequence PRIVATE ${PROJECT_SOURCE_DIR}/tests)
vifault_setup_target(e2e_box_sequence)
