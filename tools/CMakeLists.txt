# Command-line tools over the domain library (no DDS).
add_executable(cobsp-reference cobsp_reference.cpp)
target_link_libraries(cobsp-reference PRIVATE cobsp_io)
cobsp_configure_target(cobsp-reference)

add_executable(cobsp-sim cobsp_sim.cpp)
target_link_libraries(cobsp-sim PRIVATE cobsp_sim)
cobsp_configure_target(cobsp-sim)

if(COBSP_BUILD_TESTS)
  # The tool on both factor-graph layouts; the test checks its JSON.
  foreach(case small_case two_robot_case)
    add_test(NAME tools.cobsp_reference.${case}
      COMMAND cobsp-reference ${PROJECT_SOURCE_DIR}/../shared/reference/gtsam/${case})
    set_tests_properties(tools.cobsp_reference.${case} PROPERTIES
      PASS_REGULAR_EXPRESSION "\"whitened_distance_between_maps\"")
  endforeach()
  # Every scenario file, every variant, with its reduced CI run count.
  foreach(scenario e1_known_region e2_goal_vs_calibration e3_bsp_vs_calib
          e4_indirect_cooperation e5_expendable_vs_bsp_mr consistency_straight)
    add_test(NAME tools.cobsp_sim.${scenario}
      COMMAND cobsp-sim ${PROJECT_SOURCE_DIR}/sim/scenarios/${scenario}.json --all-variants --ci
              --out ${CMAKE_BINARY_DIR}/sim_results/${scenario})
    set_tests_properties(tools.cobsp_sim.${scenario} PROPERTIES
      PASS_REGULAR_EXPRESSION "\"position_sigma_m\"" TIMEOUT 600)
  endforeach()
  # Closed loop from the command line: E3's three planners, one run each;
  # the table at the end is what the test looks for.
  add_test(NAME tools.cobsp_sim.e3_closed_loop
    COMMAND cobsp-sim ${PROJECT_SOURCE_DIR}/sim/scenarios/e3_bsp_vs_calib.json
            --variant shortest_path --plan Shortest-Path --plan BSP --plan BSP-Calib --runs 1
            --out ${CMAKE_BINARY_DIR}/sim_results/e3_closed_loop)
  set_tests_properties(tools.cobsp_sim.e3_closed_loop PROPERTIES
    PASS_REGULAR_EXPRESSION "shortest_path/BSP-Calib +robot 1 +arrived 1/1" TIMEOUT 900)
  # A quarter of the README's main command: E5, full environment, Expendable-MR.
  add_test(NAME tools.cobsp_sim.e5_closed_loop
    COMMAND cobsp-sim ${PROJECT_SOURCE_DIR}/sim/scenarios/e5_expendable_vs_bsp_mr.json
            --variant full --plan Expendable-MR --runs 1
            --out ${CMAKE_BINARY_DIR}/sim_results/e5_closed_loop)
  set_tests_properties(tools.cobsp_sim.e5_closed_loop PROPERTIES
    PASS_REGULAR_EXPRESSION "full/Expendable-MR +robot 1 +arrived 1/1" TIMEOUT 900)
endif()
