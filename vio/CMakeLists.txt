# Backend (MSCKF) and frontend (feature tracking). Files under src/ are globbed so the backend
# and the frontend can grow independently. include/vifault/vio holds what a user needs (the
# filter, its config, health and state, the frontend); the filter's units keep their private
# headers beside their sources in src/msckf, included by relative path.
file(GLOB_RECURSE _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(_src)
  vifault_library(vio SOURCES ${_src} PUBLIC_DEPS vifault::core
  PRIVATE_DEPS opencv::imgproc opencv::video opencv::features2d opencv::calib3d)
endif()
