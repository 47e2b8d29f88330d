include(GoogleTest)

add_library(cobsp_test_support STATIC support/sample_messages.cpp)
target_include_directories(cobsp_test_support PUBLIC support)
target_link_libraries(cobsp_test_support PUBLIC cobsp_msg)
cobsp_configure_target(cobsp_test_support)

# cobsp_add_test(name sources... LIBS libs...)
function(cobsp_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} cobsp_test_support GTest::gtest_main)
  cobsp_configure_target(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

cobsp_add_test(msg_validate_test SOURCES msg/validate_test.cpp LIBS cobsp_msg)

if(COBSP_WITH_DDS)
  add_subdirectory(transport)
  add_subdirectory(network)
endif()
