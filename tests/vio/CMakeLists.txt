# Every test_*.cpp here goes into one doctest executable for the module.
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
if(_src)
  vifault_test(vio SOURCES ${_src} DEPS vifault::vio vifault::render vifault::app vifault_test_main)
  target_include_directories(test_vio PRIVATE ${PROJECT_SOURCE_DIR}/tests)
endif()
