# The team's nodes as DDS services, and a whole team over DDS in one
# process (services/dds_team.hpp).
add_library(cobsp_services team_services.cpp dds_team.cpp service_main.cpp team_status.cpp
  message_json.cpp)
target_include_directories(cobsp_services PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cobsp_services PUBLIC cobsp_sim cobsp_transport)
cobsp_configure_target(cobsp_services)

# The services as processes; next to `cobsp`, which starts them for
# `cobsp run --processes` (cobsp-sensors: the runner's side of one run, for
# services started by hand, by units or on other hosts).
foreach(service estimator planner sensors)
  add_executable(cobsp-${service} cobsp_${service}.cpp)
  target_link_libraries(cobsp-${service} PRIVATE cobsp_services)
  set_target_properties(cobsp-${service} PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tools)
  cobsp_configure_target(cobsp-${service})
endforeach()
# `cmake --install build/release` (default prefix /usr/local): what the
# units in deploy/systemd start.
install(TARGETS cobsp-estimator cobsp-planner cobsp-sensors RUNTIME DESTINATION bin)

add_executable(cobsp-belief-exchange belief_exchange_demo.cpp)
target_link_libraries(cobsp-belief-exchange PRIVATE cobsp_transport)
cobsp_configure_target(cobsp-belief-exchange)

if(COBSP_BUILD_TESTS)
  add_test(NAME services.belief_exchange
    COMMAND cobsp-belief-exchange --keyframes 3 --period-ms 50
            --domain 26 --out ${CMAKE_CURRENT_BINARY_DIR}/test_results)
  set_tests_properties(services.belief_exchange PROPERTIES TIMEOUT 60)
endif()
