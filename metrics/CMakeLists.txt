file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(_src)
  vifault_library(metrics SOURCES ${_src} PUBLIC_DEPS vifault::core)
endif()
