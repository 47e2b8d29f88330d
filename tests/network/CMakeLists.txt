# Network-scope tests: shell scripts around the transport peer. They need
# root (CI runs as root) and exit 77, reported as skipped, otherwise.
foreach(script localhost_only_test netns_discovery_test)
  add_test(NAME network.${script}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/${script}.sh $<TARGET_FILE:cobsp_transport_peer>)
  set_tests_properties(network.${script} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endforeach()

# The team across three namespaces (deploy/netns-team.sh): clean link, 20%
# loss, a 30 s partition; each equals `cobsp sim` in memory.
cobsp_add_test(network_netns_team_test
  SOURCES netns_team_test.cpp LIBS cobsp_core TIMEOUT 1200)
target_compile_definitions(network_netns_team_test PRIVATE
  COBSP_TOOL="$<TARGET_FILE:cobsp>"
  COBSP_NETNS_TEAM="${PROJECT_SOURCE_DIR}/deploy/netns-team.sh"
  COBSP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/sim/scenarios"
  COBSP_TEST_OUTPUT_DIR="${CMAKE_BINARY_DIR}/netns_results")
add_dependencies(network_netns_team_test cobsp cobsp-estimator cobsp-planner)
