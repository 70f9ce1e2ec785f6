file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(_src)
  vifault_library(faults SOURCES ${_src} PUBLIC_DEPS vifault::core PRIVATE_DEPS opencv::imgproc opencv::imgcodecs)
endif()
