# The OpenVINS runner (GPL-3.0, see NOTICE): built by build.sh against an OpenVINS checkout
# whose ov_msckf library build.sh built without ROS. Never part of the vifault build.
cmake_minimum_required(VERSION 3.16)
project(vifault_openvins CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(OPENVINS_DIR "" CACHE PATH "OpenVINS checkout (holding ov_core, ov_init, ov_msckf)")
set(OPENVINS_LIB "" CACHE FILEPATH "libov_msckf_lib.so built from OPENVINS_DIR")
if(NOT EXISTS "${OPENVINS_DIR}/ov_msckf/src/core/VioManager.h")
  message(FATAL_ERROR "OPENVINS_DIR=${OPENVINS_DIR}: not an OpenVINS checkout")
endif()
find_package(Eigen3 REQUIRED)
find_package(OpenCV 4 REQUIRED)
find_package(Boost REQUIRED COMPONENTS system filesystem thread date_time)
find_package(Ceres REQUIRED)
add_executable(vifault_openvins vifault_openvins.cpp)
# The same switches the library was built with (its headers read them).
target_compile_definitions(vifault_openvins PRIVATE ROS_AVAILABLE=0 ENABLE_ARUCO_TAGS=0)
target_include_directories(vifault_openvins PRIVATE
  ${OPENVINS_DIR}/ov_msckf/src ${OPENVINS_DIR}/ov_core/src ${OPENVINS_DIR}/ov_init/src
  ${EIGEN3_INCLUDE_DIR} ${Boost_INCLUDE_DIRS} ${CERES_INCLUDE_DIRS})
target_link_libraries(vifault_openvins PRIVATE ${OPENVINS_LIB} ${OpenCV_LIBRARIES}
  ${Boost_LIBRARIES} ${CERES_LIBRARIES})
get_filename_component(_ov_lib_dir "${OPENVINS_LIB}" DIRECTORY)
set_target_properties(vifault_openvins PROPERTIES BUILD_RPATH "${_ov_lib_dir}")
