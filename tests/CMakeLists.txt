# One doctest executable per module (tests/<module>/), registered with CTest.
add_library(vifault_test_main STATIC test_main.cpp)
target_link_libraries(vifault_test_main PUBLIC doctest::doctest)
foreach(mod core sim render faults metrics vio app e2e hardening fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${mod}/CMakeLists.txt)
    add_subdirectory(${mod})
  endif()
endforeach()

# The opt-in OpenVINS check (make test-openvins OPENVINS_DIR=...; docs/estimators.md): needs
# the runner that estimators/openvins/build.sh builds, so never part of `make test`.
option(VIFAULT_OPENVINS_TEST "register the CTest entry 'openvins' (label openvins)" OFF)
if(VIFAULT_OPENVINS_TEST)
  add_test(NAME openvins
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/openvins/test_openvins.sh $<TARGET_FILE:vifault>
                   ${PROJECT_SOURCE_DIR}/estimators/openvins/openvins.json)
  set_tests_properties(openvins PROPERTIES LABELS openvins TIMEOUT 900)
  add_test(NAME openvins.rigs
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/openvins/test_openvins_rigs.sh $<TARGET_FILE:vifault>
                   ${PROJECT_SOURCE_DIR}/estimators/openvins/openvins.json
                   ${PROJECT_SOURCE_DIR}/rigs)
  set_tests_properties(openvins.rigs PROPERTIES LABELS openvins TIMEOUT 1200)
endif()
