# Benchmarks (Google Benchmark). Speed is claimed here, as ratios against a
# baseline measured in the same run, and recorded in docs/performance.md.
if(COBSP_WITH_DDS)
# Each raw baseline sees only its own vendor's generated header (both are
# named cobsp_messages.h).
add_library(cobsp_bench_raw_cyclone STATIC pingpong_cyclone.cpp)
target_include_directories(cobsp_bench_raw_cyclone PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cobsp_bench_raw_cyclone
  PUBLIC cobsp_transport PRIVATE cobsp_transport_cyclone cobsp_idl_cyclone)
cobsp_configure_target(cobsp_bench_raw_cyclone)

add_library(cobsp_bench_pingpong STATIC pingpong.cpp)
target_include_directories(cobsp_bench_pingpong PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cobsp_bench_pingpong
  PUBLIC cobsp_transport cobsp_bench_raw_cyclone
  PRIVATE cobsp_transport_fastdds cobsp_idl_fastdds)
cobsp_configure_target(cobsp_bench_pingpong)

add_executable(cobsp_bench_pong bench_pong.cpp)
target_link_libraries(cobsp_bench_pong PRIVATE cobsp_bench_pingpong)
cobsp_configure_target(cobsp_bench_pong)

add_executable(cobsp_transport_bench transport_bench.cpp)
target_link_libraries(cobsp_transport_bench PRIVATE cobsp_bench_pingpong benchmark::benchmark)
target_compile_definitions(cobsp_transport_bench PRIVATE
  COBSP_BENCH_PONG="$<TARGET_FILE:cobsp_bench_pong>")
add_dependencies(cobsp_transport_bench cobsp_bench_pong)
cobsp_configure_target(cobsp_transport_bench)

# The team in memory against the team over DDS (services/dds_team.hpp).
add_executable(cobsp_team_bench team_bench.cpp main_on_heap.cpp)
target_link_libraries(cobsp_team_bench PRIVATE cobsp_services benchmark::benchmark)
target_compile_definitions(cobsp_team_bench PRIVATE
  COBSP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/sim/scenarios"
  COBSP_SERVICE_DIR="$<TARGET_FILE_DIR:cobsp-estimator>")
add_dependencies(cobsp_team_bench cobsp-estimator cobsp-planner)
cobsp_configure_target(cobsp_team_bench)

add_executable(cobsp_message_bench message_bench.cpp)
target_link_libraries(cobsp_message_bench PRIVATE
  cobsp_bench_pingpong cobsp_transport_fastdds cobsp_idl_fastdds benchmark::benchmark)
cobsp_configure_target(cobsp_message_bench)

endif()

add_executable(cobsp_estimation_bench estimation_bench.cpp main_on_heap.cpp)
target_link_libraries(cobsp_estimation_bench PRIVATE cobsp_io benchmark::benchmark)
target_compile_definitions(cobsp_estimation_bench PRIVATE
  COBSP_REFERENCE_DIR="${PROJECT_SOURCE_DIR}/../shared/reference/gtsam")
cobsp_configure_target(cobsp_estimation_bench)

add_executable(cobsp_planning_bench planning_bench.cpp main_on_heap.cpp)
target_link_libraries(cobsp_planning_bench PRIVATE cobsp_sim benchmark::benchmark)
target_compile_definitions(cobsp_planning_bench PRIVATE
  COBSP_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/sim/scenarios")
cobsp_configure_target(cobsp_planning_bench)
