vifault_test(core SOURCES test_lie.cpp test_camera.cpp test_rng.cpp test_config.cpp
             test_sequence.cpp test_png_io.cpp test_hostile_values.cpp DEPS vifault::core opencv::imgcodecs vifault_test_main)
target_include_directories(test_core PRIVATE ${PROJECT_SOURCE_DIR}/tests)
