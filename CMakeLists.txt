cmake_minimum_required(VERSION 3.22)
project(vifault VERSION 0.1.0 LANGUAGES CXX C)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(VIFAULT_SANITIZE "Build our targets with ASan + UBSan" OFF)
option(VIFAULT_WERROR "Treat warnings as errors on our targets" ON)
option(VIFAULT_BUILD_BENCH "Build benchmarks" ON)
set(VIFAULT_TEST_ARGS "" CACHE STRING "Extra doctest arguments for every test suite")

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(VifaultTargets)
include(VifaultDeps)

enable_testing()

# Dependencies point down this list, never back up (see DESIGN.md).
foreach(dir core render sim scenes faults metrics vio app bench tests)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    if(dir STREQUAL "bench" AND NOT VIFAULT_BUILD_BENCH)
      continue()
    endif()
    add_subdirectory(${dir})
  endif()
endforeach()
