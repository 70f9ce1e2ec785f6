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

# vifault_test(name SOURCES ... DEPS ...): a doctest executable registered with CTest.
function(vifault_test name)
  cmake_parse_arguments(A "" "TIMEOUT" "SOURCES;DEPS" ${ARGN})
  add_executable(test_${name} ${A_SOURCES})
  target_link_libraries(test_${name} PRIVATE ${A_DEPS} doctest::doctest)
  target_compile_definitions(test_${name} PRIVATE
    VIFAULT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    VIFAULT_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
  vifault_setup_target(test_${name})
  # VIFAULT_TEST_ARGS (a cache variable) passes doctest options to every suite, e.g. the
  # sanitizer build skips the long cases with --test-case-exclude=slow:*.
  add_test(NAME ${name} COMMAND test_${name} ${VIFAULT_TEST_ARGS}
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  if(NOT A_TIMEOUT)
    set(A_TIMEOUT 600)
  endif()
  set_tests_properties(${name} PROPERTIES TIMEOUT ${A_TIMEOUT})
endfunction()
