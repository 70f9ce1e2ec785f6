# Off-screen stereo renderer: OSMesa / EGL contexts, assimp scenes, lens warp, sensor model.
find_package(assimp REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)

file(GLOB _src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
vifault_library(render SOURCES ${_src}
  PUBLIC_DEPS vifault::core opencv::core
  PRIVATE_DEPS opencv::imgproc opencv::imgcodecs assimp::assimp PkgConfig::OSMESA PkgConfig::EGL)
# The default scene is generated at build time by scenes/ (see scenes/CMakeLists.txt).
set(VIFAULT_DEFAULT_SCENE_JSON ${PROJECT_BINARY_DIR}/scenes/industrial_room/scene.json
    CACHE INTERNAL "Default scene of the renderer")
target_compile_definitions(vifault_render PRIVATE
  VIFAULT_DEFAULT_SCENE="${VIFAULT_DEFAULT_SCENE_JSON}")
