# Per-target settings for our own code: warnings (as errors) and sanitizers. No global flags.
function(vifault_setup_target tgt)
  target_compile_options(${tgt} PRIVATE -Wall -Wextra -Wpedantic
                                        -Wno-deprecated-enum-enum-conversion)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${tgt} PRIVATE -Wshadow=local
                                          -Wno-restrict)  # GCC 12 false positives (PR105329)
  endif()
  if(VIFAULT_WERROR)
    target_compile_options(${tgt} PRIVATE -Werror)
  endif()
  if(VIFAULT_SANITIZE)
    target_compile_options(${tgt} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer
                                          -fno-sanitize-recover=undefined)
    target_link_options(${tgt} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()

# vifault_library(name SOURCES ... DEPS ...): a library vifault_<name> with alias vifault::<name>.
function(vifault_library name)
  cmake_parse_arguments(A "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(vifault_${name} STATIC ${A_SOURCES})
  add_library(vifault::${name} ALIAS vifault_${name})
  target_include_directories(vifault_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(vifault_${name} PUBLIC ${A_PUBLIC_DEPS} PRIVATE ${A_PRIVATE_DEPS})
  vifault_setup_target(vifault_${name})
endfunction()

# vifault_test(name SOURCES ... DEPS ... [TIMEOUT s] [SEPARATE entry=pattern ...]): a doctest
# executable registered with CTest. Each SEPARATE pair becomes its own CTest entry
# `<name>.<entry>` running the cases that match the doctest pattern (e.g. a case that may skip
# when a tool is missing, or a long acceptance case); the main entry `<name>` runs the rest.
# A suite exits 77 when a case skipped (tests/test_util.hpp, VIFAULT_SKIP), which CTest reports
# as skipped. VIFAULT_TEST_EXCLUDE (a cache variable, doctest patterns separated by commas) is
# left out of every entry, e.g. the sanitizer build leaves out the long cases with "slow:*".
set(VIFAULT_TEST_EXCLUDE "" CACHE STRING "doctest test-case patterns no CTest entry runs")
function(vifault_test name)
  cmake_parse_arguments(A "" "TIMEOUT" "SOURCES;DEPS;SEPARATE" ${ARGN})
  add_executable(test_${name} ${A_SOURCES})
  target_link_libraries(test_${name} PRIVATE ${A_DEPS} doctest::doctest)
  target_compile_definitions(test_${name} PRIVATE
    VIFAULT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  vifault_setup_target(test_${name})
  if(NOT A_TIMEOUT)
    set(A_TIMEOUT 600)
  endif()
  # "diag:" cases print figures for experiments (run by hand or by scripts); never by CTest.
  set(_exclude "diag:*" ${VIFAULT_TEST_EXCLUDE})
  set(_entries)
  foreach(_pair IN LISTS A_SEPARATE)
    string(FIND "${_pair}" "=" _eq)
    if(_eq LESS 1)
      message(FATAL_ERROR "vifault_test(${name}): SEPARATE wants entry=pattern, got '${_pair}'")
    endif()
    string(SUBSTRING "${_pair}" 0 ${_eq} _entry)
    math(EXPR _p0 "${_eq} + 1")
    string(SUBSTRING "${_pair}" ${_p0} -1 _pattern)
    list(APPEND _exclude "${_pattern}")
    # An entry whose cases this build leaves out altogether (e.g. "slow:..." under the
    # sanitizers) is not registered: it would run nothing.
    set(_left_out FALSE)
    foreach(_ex IN LISTS VIFAULT_TEST_EXCLUDE)
      string(REGEX REPLACE "\\*$" "" _prefix "${_ex}")
      string(FIND "${_pattern}" "${_prefix}" _at)
      if(_at EQUAL 0)
        set(_left_out TRUE)
      endif()
    endforeach()
    if(_left_out)
      continue()
    endif()
    list(APPEND _entries "${_entry}")
    set(_pattern_${_entry} "${_pattern}")
  endforeach()
  list(JOIN _exclude "," _exclude_arg)
  set(_args)
  if(_exclude_arg)
    set(_args "--test-case-exclude=${_exclude_arg}")
  endif()
  add_test(NAME ${name} COMMAND test_${name} ${_args} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(${name} PROPERTIES TIMEOUT ${A_TIMEOUT} SKIP_RETURN_CODE 77)
  foreach(_entry IN LISTS _entries)
    set(_ex_list "diag:*" ${VIFAULT_TEST_EXCLUDE})
    list(JOIN _ex_list "," _ex)
    set(_args "--test-case=${_pattern_${_entry}}" "--test-case-exclude=${_ex}")
    add_test(NAME ${name}.${_entry} COMMAND test_${name} ${_args}
             WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(${name}.${_entry} PROPERTIES TIMEOUT ${A_TIMEOUT} SKIP_RETURN_CODE 77)
  endforeach()
endfunction()
