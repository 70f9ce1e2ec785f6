# One doctest executable per module (tests/<module>/), registered with CTest.
add_library(vifault_test_main STATIC test_main.cpp)
target_link_libraries(vifault_test_main PUBLIC doctest::doctest)
foreach(mod core sim render faults metrics vio app e2e hardening fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${mod}/CMakeLists.txt)
    add_subdirectory(${mod})
  endif()
endforeach()
