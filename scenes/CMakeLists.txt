# The default industrial room: a generator program writes OBJ + MTL + PNG textures + scene.json
# into the build folder at build time (deterministic; no downloaded assets).
add_executable(generate_industrial_room generate_industrial_room.cpp room_textures.cpp)
target_link_libraries(generate_industrial_room PRIVATE vifault::core opencv::imgproc
                      opencv::imgcodecs)
vifault_setup_target(generate_industrial_room)

set(_room ${PROJECT_BINARY_DIR}/scenes/industrial_room)
add_custom_command(
  OUTPUT ${_room}/scene.json
  COMMAND generate_industrial_room ${_room}
  DEPENDS generate_industrial_room
  COMMENT "Generating the industrial room scene in ${_room}"
  VERBATIM)
add_custom_target(industrial_room_scene ALL DEPENDS ${_room}/scene.json)
# Whatever links the renderer gets the default scene built first.
if(TARGET vifault_render)
  add_dependencies(vifault_render industrial_room_scene)
endif()
# Installed beside the binary, where render's default_scene_path() looks for it.
install(DIRECTORY ${_room}/ DESTINATION ${VIFAULT_INSTALL_DATADIR}/scenes/industrial_room)
