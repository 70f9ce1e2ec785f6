# libspng (Debian libspng-dev) encodes and decodes the sequences' PNGs (src/png_io.cpp).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SPNG REQUIRED IMPORTED_TARGET GLOBAL spng)

vifault_library(core
  SOURCES src/lie.cpp src/rng.cpp src/camera.cpp src/io.cpp src/config.cpp src/sequence.cpp
          src/trajectory_io.cpp src/config_keys.cpp
          src/frame_store.cpp src/allocator.cpp src/png_io.cpp src/yaml.cpp src/rig.cpp
  PUBLIC_DEPS Eigen3::Eigen nlohmann_json::nlohmann_json opencv::core
  PRIVATE_DEPS opencv::imgcodecs yaml-cpp PkgConfig::SPNG)
