include(GoogleTest)

add_library(cobsp_test_support STATIC support/sample_messages.cpp)
target_include_directories(cobsp_test_support PUBLIC support)
target_link_libraries(cobsp_test_support PUBLIC cobsp_msg)
cobsp_configure_target(cobsp_test_support)

# cobsp_add_test(name SOURCES sources... LIBS libs... [TIMEOUT seconds])
function(cobsp_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;LIBS" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} cobsp_test_support GTest::gtest_main)
  cobsp_configure_target(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${ARG_TIMEOUT})
endfunction()

set(COBSP_REFERENCE_DIR "${PROJECT_SOURCE_DIR}/../shared/reference/gtsam" CACHE PATH
    "GTSAM reference data (../shared/reference/gtsam)")
target_link_libraries(cobsp_test_support PUBLIC nlohmann_json::nlohmann_json)
target_compile_definitions(cobsp_test_support PUBLIC COBSP_REFERENCE_DIR="${COBSP_REFERENCE_DIR}")

cobsp_add_test(core_allocator_test SOURCES core/allocator_test.cpp LIBS cobsp_core)
cobsp_add_test(core_parallel_test SOURCES core/parallel_test.cpp LIBS cobsp_core)
cobsp_add_test(msg_validate_test SOURCES msg/validate_test.cpp LIBS cobsp_msg)
cobsp_add_test(msg_digest_test SOURCES msg/digest_test.cpp LIBS cobsp_msg)
cobsp_add_test(geometry_so3_test SOURCES geometry/so3_test.cpp LIBS cobsp_geometry)
cobsp_add_test(imu_preintegration_test SOURCES imu/preintegration_test.cpp LIBS cobsp_graph)
cobsp_add_test(graph_factors_test SOURCES graph/factors_test.cpp LIBS cobsp_graph)
cobsp_add_test(graph_sparse_cholesky_test SOURCES graph/sparse_cholesky_test.cpp LIBS cobsp_graph)
cobsp_add_test(graph_dense_inverse_test SOURCES graph/dense_inverse_test.cpp LIBS cobsp_graph)
cobsp_add_test(graph_sqrt_elimination_test SOURCES graph/sqrt_elimination_test.cpp
  LIBS cobsp_graph)
cobsp_add_test(graph_index_runs_test SOURCES graph/index_runs_test.cpp LIBS cobsp_graph)
cobsp_add_test(graph_dense_kernels_test SOURCES graph/dense_kernels_test.cpp LIBS cobsp_graph)
# A module with the previous tables' entry points, which the loader must
# refuse; and the real modules, by path.
add_library(cobsp_test_stale_kernels MODULE graph/stale_kernels_module.cpp)
target_include_directories(cobsp_test_stale_kernels PRIVATE ${PROJECT_SOURCE_DIR}/common)
target_link_libraries(cobsp_test_stale_kernels PRIVATE Eigen3::Eigen)
cobsp_configure_target(cobsp_test_stale_kernels)
add_dependencies(graph_dense_kernels_test cobsp_test_stale_kernels cobsp_dense_avx2
  cobsp_dense_avx512)
target_compile_definitions(graph_dense_kernels_test PRIVATE
  COBSP_TEST_STALE_MODULE="$<TARGET_FILE:cobsp_test_stale_kernels>"
  COBSP_TEST_AVX2_MODULE="$<TARGET_FILE:cobsp_dense_avx2>"
  COBSP_TEST_AVX512_MODULE="$<TARGET_FILE:cobsp_dense_avx512>")
cobsp_add_test(graph_reference_test SOURCES graph/reference_test.cpp LIBS cobsp_io)
cobsp_add_test(graph_marginalization_test SOURCES graph/marginalization_test.cpp LIBS cobsp_io)
cobsp_add_test(graph_incremental_smoother_test SOURCES graph/incremental_smoother_test.cpp
  LIBS cobsp_io)
cobsp_add_test(graph_indirect_update_test SOURCES graph/indirect_update_test.cpp LIBS cobsp_graph)
cobsp_add_test(estimation_raw_case_test SOURCES estimation/raw_case_test.cpp LIBS cobsp_io)
cobsp_add_test(motion_heading_motion_test SOURCES motion/heading_motion_test.cpp LIBS cobsp_sim)
cobsp_add_test(sim_scenario_test SOURCES sim/scenario_test.cpp LIBS cobsp_sim)
cobsp_add_test(sim_experiments_test SOURCES sim/experiments_test.cpp LIBS cobsp_sim)
cobsp_add_test(sim_closed_loop_test SOURCES sim/closed_loop_test.cpp LIBS cobsp_sim)
cobsp_add_test(sim_nodes_test SOURCES sim/nodes_test.cpp LIBS cobsp_sim)
cobsp_add_test(sim_sensor_simulator_test SOURCES sim/sensor_simulator_test.cpp LIBS cobsp_sim)
cobsp_add_test(sim_evaluator_accuracy_test SOURCES sim/evaluator_accuracy_test.cpp
  LIBS cobsp_sim)
foreach(t sim_scenario_test sim_experiments_test sim_closed_loop_test sim_nodes_test
    sim_sensor_simulator_test sim_evaluator_accuracy_test)
  target_compile_definitions(${t} PRIVATE COBSP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/sim/scenarios")
endforeach()
cobsp_add_test(planning_future_belief_test SOURCES planning/future_belief_test.cpp
  LIBS cobsp_planning cobsp_sim)
cobsp_add_test(planning_objectives_test SOURCES planning/objectives_test.cpp LIBS cobsp_planning)
cobsp_add_test(planning_decision_test SOURCES planning/decision_test.cpp
  LIBS cobsp_planning cobsp_sim)
cobsp_add_test(planning_refinement_test SOURCES planning/refinement_test.cpp LIBS cobsp_planning)
cobsp_add_test(planning_roadmap_test SOURCES planning/roadmap_test.cpp LIBS cobsp_planning)
cobsp_add_test(planning_candidate_evaluator_test SOURCES planning/candidate_evaluator_test.cpp
  LIBS cobsp_planning cobsp_sim)
cobsp_add_test(estimation_input_test SOURCES estimation/estimator_input_test.cpp LIBS cobsp_estimation)

# The command-line tools run as a user runs them (tests/tools/): exit code and
# the values of the JSON they print.
cobsp_add_test(tools_cobsp_reference_test
  SOURCES tools/cobsp_reference_test.cpp LIBS cobsp_core Eigen3::Eigen)
cobsp_add_test(tools_rtps_capture_test
  SOURCES tools/rtps_capture_test.cpp LIBS cobsp_commands)
cobsp_add_test(tools_cobsp_sim_test
  SOURCES tools/cobsp_sim_test.cpp LIBS cobsp_core TIMEOUT 900)
target_compile_definitions(tools_cobsp_reference_test PRIVATE
  COBSP_REFERENCE_TOOL="$<TARGET_FILE:cobsp-reference>"
  COBSP_TEST_OUTPUT_DIR="${CMAKE_BINARY_DIR}/tool_results")
target_compile_definitions(tools_cobsp_sim_test PRIVATE
  COBSP_SIM_TOOL="$<TARGET_FILE:cobsp-sim>"
  COBSP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/sim/scenarios"
  COBSP_TEST_OUTPUT_DIR="${CMAKE_BINARY_DIR}/sim_results")
# The analysis behind docs/planning.md's bracket table, on plans whose
# brackets are known by hand (python3: deploy/install-deps.sh).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME tools.bracket_widths
  COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/tools/bracket_widths_test.py
          ${PROJECT_SOURCE_DIR}/tools/bracket_widths.py)
add_test(NAME tools.compare_plans
  COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/tools/compare_plans_test.py
          ${PROJECT_SOURCE_DIR}/tools/compare_plans.py)
add_dependencies(tools_cobsp_reference_test cobsp-reference)
add_dependencies(tools_cobsp_sim_test cobsp-sim)

if(COBSP_WITH_DDS)
  # The team over DDS in one process, on each backend and mixed.
  cobsp_add_test(services_dds_team_test SOURCES services/dds_team_test.cpp LIBS cobsp_services
    TIMEOUT 600)
  target_compile_definitions(services_dds_team_test PRIVATE
    COBSP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/sim/scenarios"
    COBSP_SERVICE_DIR="$<TARGET_FILE_DIR:cobsp-estimator>")
  add_dependencies(services_dds_team_test cobsp-estimator cobsp-planner)
  cobsp_add_test(tools_cobsp_run_test
    SOURCES tools/cobsp_run_test.cpp LIBS cobsp_core TIMEOUT 600)
  target_compile_definitions(tools_cobsp_run_test PRIVATE
    COBSP_TOOL="$<TARGET_FILE:cobsp>"
    COBSP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/sim/scenarios"
    COBSP_TEST_OUTPUT_DIR="${CMAKE_BINARY_DIR}/run_results")
  add_dependencies(tools_cobsp_run_test cobsp)
  add_subdirectory(transport)
  add_subdirectory(network)
endif()
