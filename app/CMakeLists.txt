# The vifault command line. Every app/cmd_<name>.cpp is a subcommand; the registry header is
# generated from the file list so adding a command never touches main.cpp.
file(GLOB VIFAULT_CMD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
list(SORT VIFAULT_CMD_SOURCES)
set(_cmds "")
foreach(src ${VIFAULT_CMD_SOURCES})
  get_filename_component(n ${src} NAME_WE)
  string(REPLACE "cmd_" "" n ${n})
  string(APPEND _cmds " VIFAULT_COMMAND(${n})")
endforeach()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/gen/vifault_commands.inc
     CONTENT "#define VIFAULT_COMMANDS${_cmds}\n")
# The version header names the commit: regenerated at every build (rewritten only on a change).
find_package(Git QUIET)
set(_version_args -DIN=${CMAKE_CURRENT_SOURCE_DIR}/version.hpp.in
    -DOUT=${CMAKE_CURRENT_BINARY_DIR}/gen/vifault/app/version.hpp -DSRC=${PROJECT_SOURCE_DIR}
    -DGIT=${GIT_EXECUTABLE} -DPROJECT_VERSION=${PROJECT_VERSION})
execute_process(COMMAND ${CMAKE_COMMAND} ${_version_args} -P
                ${CMAKE_CURRENT_SOURCE_DIR}/version.cmake)
add_custom_target(vifault_version
  COMMAND ${CMAKE_COMMAND} ${_version_args} -P ${CMAKE_CURRENT_SOURCE_DIR}/version.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/gen/vifault/app/version.hpp
  COMMENT "Version header (commit)" VERBATIM)

# Library part of the app (pipelines that campaigns and tests call in memory).
file(GLOB VIFAULT_APP_LIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
set(_app_deps vifault::core)
foreach(m sim render faults metrics vio)
  if(TARGET vifault::${m})
    list(APPEND _app_deps vifault::${m})
  endif()
endforeach()
vifault_library(app SOURCES progress.cpp ${VIFAULT_APP_LIB_SOURCES}
  PUBLIC_DEPS ${_app_deps} CLI11::CLI11 Threads::Threads)
target_include_directories(vifault_app PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/gen)
target_link_libraries(vifault_app PRIVATE yaml-cpp)
# Shipped files (estimators/, scripts/) found beside the source tree when not installed.
target_compile_definitions(vifault_app PRIVATE VIFAULT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(vifault_app vifault_version)

add_executable(vifault main.cpp ${VIFAULT_CMD_SOURCES})
target_link_libraries(vifault PRIVATE vifault::app)
vifault_setup_target(vifault)
target_compile_definitions(vifault PRIVATE VIFAULT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
install(TARGETS vifault RUNTIME DESTINATION bin)
