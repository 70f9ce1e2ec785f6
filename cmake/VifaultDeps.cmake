# Third-party dependencies, all from Debian packages (scripts/install_deps.sh installs them).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.9 REQUIRED)
find_package(doctest REQUIRED)
find_package(CLI11 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)

# OpenCV: Debian's component packages (libopencv-core-dev, ...) ship no CMake config (only the
# libopencv-dev meta package does), so find the components we use directly.
find_path(OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
foreach(comp core imgproc imgcodecs features2d video calib3d)
  find_library(OPENCV_${comp}_LIB opencv_${comp} REQUIRED)
  add_library(opencv::${comp} UNKNOWN IMPORTED)
  set_target_properties(opencv::${comp} PROPERTIES
    IMPORTED_LOCATION ${OPENCV_${comp}_LIB}
    INTERFACE_INCLUDE_DIRECTORIES ${OPENCV_INCLUDE_DIR})
endforeach()
