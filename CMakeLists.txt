cmake_minimum_required(VERSION 3.22)
project(vifault VERSION 0.1.0 LANGUAGES CXX C)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# ccache (Debian's package, installed by scripts/install_deps.sh) in front of the compiler when
# it is there: a second build of the same sources, also from another clone, costs seconds.
# CCACHE_BASEDIR makes the paths it hashes relative to the source tree; CCACHE_NOHASHDIR keeps
# the build folder's name out of the hash (the debug info of the sanitizer build holds it).
option(VIFAULT_CCACHE "Compile through ccache when it is installed" ON)
find_program(VIFAULT_CCACHE_EXE ccache)
if(VIFAULT_CCACHE AND VIFAULT_CCACHE_EXE)
  set(_ccache ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${CMAKE_CURRENT_SOURCE_DIR} CCACHE_NOHASHDIR=1
              ${VIFAULT_CCACHE_EXE})
  set(CMAKE_C_COMPILER_LAUNCHER ${_ccache})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${_ccache})
endif()

option(VIFAULT_SANITIZE "Build our targets with ASan + UBSan" OFF)
option(VIFAULT_WERROR "Treat warnings as errors on our targets" ON)
option(VIFAULT_BUILD_BENCH "Build benchmarks" ON)

# AVX2 + FMA (x86-64-v3) for all of our code, when the build machine has them: Eigen's
# kernels then run 1.4-2.1x faster (bench_vio, docs/experiments.md). Project-wide, not per target:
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

# `cmake --install build --prefix P`: the binary in P/bin, what it reads at run time under
# P/share/vifault (the report script, default configs, campaigns, fault plans, data/ and the
# generated industrial room from scenes/). The binary finds them from its own location
# (core/include/vifault/core/resources.hpp), so the layout bin/ + share/vifault/ is fixed.
set(VIFAULT_INSTALL_DATADIR share/vifault)
install(FILES scripts/report.py DESTINATION ${VIFAULT_INSTALL_DATADIR}/scripts)
install(DIRECTORY configs campaigns plans data DESTINATION ${VIFAULT_INSTALL_DATADIR})
install(DIRECTORY estimators DESTINATION ${VIFAULT_INSTALL_DATADIR} PATTERN build EXCLUDE)
install(FILES LICENSE CITATION.cff README.md DESTINATION share/doc/vifault)
file(STRINGS CITATION.cff _cff_version REGEX "^version:")
if(NOT _cff_version STREQUAL "version: ${PROJECT_VERSION}")
  message(FATAL_ERROR "CITATION.cff says '${_cff_version}', the project is ${PROJECT_VERSION}")
endif()

# Dependencies point down this list, never back up (see DESIGN.md).
foreach(dir core render sim scenes faults metrics vio app bench tests)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    if(dir STREQUAL "bench" AND NOT VIFAULT_BUILD_BENCH)
      continue()
    endif()
    add_subdirectory(${dir})
  endif()
endforeach()

# The installed tree on its own: install into a temporary prefix, hide the source and build
# trees, run a campaign and a report from another folder (scripts/test_install.sh). A packaging
# check and a long one under the sanitizers (about 3 minutes), so that pass leaves it out with
# the other slow cases.
if(NOT "slow:*" IN_LIST VIFAULT_TEST_EXCLUDE)
  add_test(NAME install COMMAND ${PROJECT_SOURCE_DIR}/scripts/test_install.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(install PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
endif()
