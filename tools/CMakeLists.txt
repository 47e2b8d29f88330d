# Command-line tools. The commands are functions (sim_command,
# reference_command) that cobsp-sim and cobsp-reference run alone and
# `cobsp` runs as subcommands, with `cobsp run` over DDS.
add_library(cobsp_commands STATIC sim_command.cpp reference_command.cpp rtps_capture.cpp)
target_include_directories(cobsp_commands PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cobsp_commands PUBLIC cobsp_sim cobsp_io)
cobsp_configure_target(cobsp_commands)

add_executable(cobsp-reference cobsp_reference.cpp)
target_link_libraries(cobsp-reference PRIVATE cobsp_commands)
cobsp_configure_target(cobsp-reference)

add_executable(cobsp-sim cobsp_sim.cpp)
target_link_libraries(cobsp-sim PRIVATE cobsp_commands)
cobsp_configure_target(cobsp-sim)

if(COBSP_WITH_DDS)
  add_executable(cobsp cobsp.cpp)
  target_link_libraries(cobsp PRIVATE cobsp_commands cobsp_services)
  cobsp_configure_target(cobsp)
  install(TARGETS cobsp RUNTIME DESTINATION bin)
endif()

# Their tests (exit code and values of the JSON they print) are in
# tests/tools/.
