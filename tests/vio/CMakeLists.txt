# Every test_*.cpp here goes into one doctest executable for the module. The two acceptance
# cases (simulated tracks, 20 x 60 s with negative controls; rendered room, 20 s with a
# vision-off control) and the Monte Carlo with its control (the longest case under the
# sanitizers) are CTest entries of their own, so they run beside the rest.
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
if(_src)
  vifault_test(vio SOURCES ${_src} DEPS vifault::vio vifault::render vifault::app vifault_test_main
               TIMEOUT 1200
               SEPARATE "acceptance_tracks=slow: acceptance on simulated*"
                        "acceptance_rendered=slow: acceptance on rendered*"
                        "monte_carlo=filter from truth: not overconfident*")
  target_include_directories(test_vio PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  if(TARGET industrial_room_scene)
    add_dependencies(test_vio industrial_room_scene)
  endif()
endif()
