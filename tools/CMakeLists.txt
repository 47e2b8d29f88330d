# Command-line tools over the domain library (no DDS).
add_executable(cobsp-reference cobsp_reference.cpp)
target_link_libraries(cobsp-reference PRIVATE cobsp_io)
cobsp_configure_target(cobsp-reference)

if(COBSP_BUILD_TESTS)
  # The tool on both factor-graph layouts; the test checks its JSON.
  foreach(case small_case two_robot_case)
    add_test(NAME tools.cobsp_reference.${case}
      COMMAND cobsp-reference ${PROJECT_SOURCE_DIR}/../shared/reference/gtsam/${case})
    set_tests_properties(tools.cobsp_reference.${case} PROPERTIES
      PASS_REGULAR_EXPRESSION "\"whitened_distance_between_maps\"")
  endforeach()
endif()
