# The team's nodes as DDS services, and a whole team over DDS in one
# process (services/dds_team.hpp).
add_library(cobsp_services team_services.cpp dds_team.cpp)
target_include_directories(cobsp_services PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cobsp_services PUBLIC cobsp_sim cobsp_transport)
cobsp_configure_target(cobsp_services)

add_executable(cobsp-belief-exchange belief_exchange_demo.cpp)
target_link_libraries(cobsp-belief-exchange PRIVATE cobsp_transport)
cobsp_configure_target(cobsp-belief-exchange)

if(COBSP_BUILD_TESTS)
  add_test(NAME services.belief_exchange
    COMMAND cobsp-belief-exchange --keyframes 3 --period-ms 50
            --domain 26 --out ${CMAKE_CURRENT_BINARY_DIR}/test_results)
  set_tests_properties(services.belief_exchange PROPERTIES TIMEOUT 60)
endif()
