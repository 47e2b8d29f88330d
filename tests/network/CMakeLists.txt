# Network-scope tests: shell scripts around the transport peer. They need
# root (CI runs as root) and exit 77, reported as skipped, otherwise.
foreach(script localhost_only_test netns_discovery_test)
  add_test(NAME network.${script}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/${script}.sh $<TARGET_FILE:cobsp_transport_peer>)
  set_tests_properties(network.${script} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endforeach()
