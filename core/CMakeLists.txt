vifault_library(core
  SOURCES src/lie.cpp src/rng.cpp src/camera.cpp src/io.cpp src/config.cpp src/sequence.cpp
          src/frame_store.cpp src/allocator.cpp
  PUBLIC_DEPS Eigen3::Eigen nlohmann_json::nlohmann_json opencv::core
  PRIVATE_DEPS opencv::imgcodecs yaml-cpp)
