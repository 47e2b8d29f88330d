# Command-line tools over the domain library (no DDS).
add_executable(cobsp-reference cobsp_reference.cpp)
target_link_libraries(cobsp-reference PRIVATE cobsp_io)
cobsp_configure_target(cobsp-reference)

add_executable(cobsp-sim cobsp_sim.cpp)
target_link_libraries(cobsp-sim PRIVATE cobsp_sim)
cobsp_configure_target(cobsp-sim)

# Their tests (exit code and values of the JSON they print) are in
# tests/tools/.
