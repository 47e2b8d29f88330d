cobsp_add_test(transport_roundtrip_test SOURCES roundtrip_test.cpp LIBS cobsp_transport)
target_compile_definitions(transport_roundtrip_test PRIVATE COBSP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(cobsp_transport_peer transport_peer.cpp)
target_link_libraries(cobsp_transport_peer PRIVATE cobsp_transport cobsp_test_support)
cobsp_configure_target(cobsp_transport_peer)

cobsp_add_test(transport_cross_process_test
  SOURCES cross_process_test.cpp
  LIBS cobsp_transport)
target_compile_definitions(transport_cross_process_test PRIVATE
  COBSP_TRANSPORT_PEER="$<TARGET_FILE:cobsp_transport_peer>")
add_dependencies(transport_cross_process_test cobsp_transport_peer)

# The hostile peer speaks raw Fast DDS, so this test sees the vendor types.
cobsp_add_test(transport_malformed_input_test
  SOURCES malformed_input_test.cpp
  LIBS cobsp_transport cobsp_transport_fastdds cobsp_idl_fastdds)
