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

# AVX2 + FMA (x86-64-v3) for all of our code, when the build machine has them: Eigen's
# kernels then run 1.4-2.1x faster (bench_vio, docs/vio.md). Project-wide, not per target:
# Eigen's fixed-size types are aligned differently with AVX, so every object file must agree.
# The binaries then need a CPU with AVX2 and FMA (2013 on); OFF builds for baseline x86-64.
# Outputs are byte-identical for the same build; the two settings differ in the last bits.
option(VIFAULT_X86_64_V3 "Use AVX2 + FMA when the build machine has them" ON)
if(VIFAULT_X86_64_V3 AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  include(CheckCXXSourceRuns)
  set(CMAKE_REQUIRED_FLAGS "-mavx2 -mfma")
  check_cxx_source_runs([[
    int main() {
      __builtin_cpu_init();
      return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") ? 0 : 1;
    }]] VIFAULT_HOST_HAS_AVX2_FMA)
  unset(CMAKE_REQUIRED_FLAGS)
  if(VIFAULT_HOST_HAS_AVX2_FMA)
    add_compile_options(-mavx2 -mfma)
    message(STATUS "vifault: AVX2 + FMA (VIFAULT_X86_64_V3=ON)")
  else()
    message(STATUS "vifault: this machine lacks AVX2/FMA: baseline x86-64 build")
  endif()
endif()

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
