# Every test_*.cpp here goes into one doctest executable for the module.
file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
if(_src)
  # A tiny renderer run as a child process (determinism under different LP_NUM_THREADS).
  add_executable(render_frame_tool render_frame_tool.cpp)
  target_link_libraries(render_frame_tool PRIVATE vifault::render opencv::imgcodecs)
  target_include_directories(render_frame_tool PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  vifault_setup_target(render_frame_tool)

  vifault_test(render SOURCES ${_src} DEPS vifault::render opencv::imgproc opencv::imgcodecs
               opencv::features2d vifault_test_main
               SEPARATE "egl=OSMesa and EGL surfaceless*")
  target_include_directories(test_render PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(test_render PRIVATE
    VIFAULT_RENDER_FRAME_TOOL="$<TARGET_FILE:render_frame_tool>"
    VIFAULT_RIGS_DIR="${PROJECT_SOURCE_DIR}/rigs")
  add_dependencies(test_render render_frame_tool)
  if(TARGET industrial_room_scene)
    add_dependencies(test_render industrial_room_scene)
  endif()
endif()
