# The domain library. Only common/transport/{fastdds,cyclone} include vendor
# headers; everything else builds and tests with COBSP_WITH_DDS=OFF.
add_library(cobsp_core core/status.cpp core/allocator.cpp core/parallel.cpp core/child_process.cpp)
target_include_directories(cobsp_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cobsp_core PUBLIC Threads::Threads)
cobsp_configure_target(cobsp_core)

add_library(cobsp_msg msg/messages.cpp msg/validate.cpp msg/digest.cpp)
target_link_libraries(cobsp_msg PUBLIC cobsp_core Eigen3::Eigen)
cobsp_configure_target(cobsp_msg)

add_library(cobsp_geometry geometry/so3.cpp geometry/se3.cpp)
target_link_libraries(cobsp_geometry PUBLIC cobsp_core Eigen3::Eigen)
cobsp_configure_target(cobsp_geometry)

add_library(cobsp_imu imu/preintegrated_imu.cpp)
target_link_libraries(cobsp_imu PUBLIC cobsp_geometry)
cobsp_configure_target(cobsp_imu)

add_library(cobsp_graph
  graph/values.cpp graph/factor.cpp graph/factors.cpp graph/factor_graph.cpp
  graph/sparse_cholesky.cpp graph/batch_solver.cpp graph/marginalization.cpp
  graph/incremental_smoother.cpp graph/keyframe_updates.cpp graph/dense_inverse.cpp
  graph/sqrt_elimination.cpp graph/index_runs.cpp graph/dense_kernels.cpp graph/dense_kernels_openblas.cpp)
target_link_libraries(cobsp_graph PUBLIC cobsp_imu PRIVATE CHOLMOD::CHOLMOD ${CMAKE_DL_LIBS})
cobsp_configure_target(cobsp_graph)
# The dense kernels again for AVX2 + FMA and for AVX-512, each in a module
# of its own (hidden visibility: its Eigen instantiations never mix with
# the baseline's), loaded at run time on CPUs that have their instructions
# (graph/dense_kernels.hpp).
function(cobsp_dense_kernel_module isa)
  set(target cobsp_dense_${isa})
  # so3: the pre-integration's rotations, compiled into the module too (it
  # links nothing of ours).
  add_library(${target} MODULE graph/dense_kernels_${isa}.cpp geometry/so3.cpp)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${target} PRIVATE Eigen3::Eigen)
  target_compile_options(${target} PRIVATE ${ARGN})
  set_target_properties(${target} PROPERTIES CXX_VISIBILITY_PRESET hidden
                                             VISIBILITY_INLINES_HIDDEN ON)
  cobsp_configure_target(${target})
  add_dependencies(cobsp_graph ${target})
  string(TOUPPER ${isa} ISA)
  target_compile_definitions(cobsp_graph PRIVATE
    COBSP_DENSE_${ISA}_MODULE="$<TARGET_FILE:${target}>")
  install(TARGETS ${target} LIBRARY DESTINATION lib/cobsp)
endfunction()
cobsp_dense_kernel_module(avx2 -mavx2 -mfma)
# GCC 12's avx512fintrin.h trips -Wmaybe-uninitialized on its own
# undefined-vector idiom (inside Eigen's AVX-512 packet code).
cobsp_dense_kernel_module(avx512 -mavx2 -mfma -mavx512f -mavx512dq -mavx512vl
                          -Wno-maybe-uninitialized)

add_library(cobsp_estimation estimation/team_estimator.cpp estimation/visual_inertial_estimator.cpp
  estimation/team_replica.cpp estimation/robot_estimator.cpp estimation/replica_repair.cpp)
target_link_libraries(cobsp_estimation PUBLIC cobsp_graph cobsp_msg)
cobsp_configure_target(cobsp_estimation)

# Robot motion model: constant speed and altitude, heading-only control with
# a bounded turn rate. The simulator's truth and the planner's nominal paths.
add_library(cobsp_motion motion/heading_motion.cpp)
target_link_libraries(cobsp_motion PUBLIC cobsp_geometry)
cobsp_configure_target(cobsp_motion)

add_library(cobsp_planning planning/future_belief.cpp planning/objectives.cpp
  planning/roadmap.cpp planning/candidates.cpp planning/candidate_evaluator.cpp planning/decision.cpp planning/refinement.cpp)
target_link_libraries(cobsp_planning PUBLIC cobsp_estimation cobsp_motion PRIVATE cobsp_ompl)
cobsp_configure_target(cobsp_planning)

# Loaders live apart from the math they feed.
add_library(cobsp_io io/reference_case.cpp io/reference_comparison.cpp io/raw_case.cpp)
target_link_libraries(cobsp_io PUBLIC cobsp_graph cobsp_estimation nlohmann_json::nlohmann_json)
cobsp_configure_target(cobsp_io)

if(COBSP_WITH_DDS)
  add_library(cobsp_transport_fastdds STATIC
    transport/fastdds/fastdds_convert.cpp
    transport/fastdds/fastdds_participant.cpp)
  target_link_libraries(cobsp_transport_fastdds PRIVATE cobsp_idl_fastdds PUBLIC cobsp_msg)
  cobsp_configure_target(cobsp_transport_fastdds)

  add_library(cobsp_transport_cyclone STATIC
    transport/cyclone/cyclone_convert.cpp
    transport/cyclone/cyclone_participant.cpp)
  target_link_libraries(cobsp_transport_cyclone PRIVATE cobsp_idl_cyclone PUBLIC cobsp_msg)
  cobsp_configure_target(cobsp_transport_cyclone)

  add_library(cobsp_transport
    transport/message_set.cpp
    transport/participant.cpp
    transport/qos.cpp)
  target_link_libraries(cobsp_transport
    PUBLIC cobsp_msg Threads::Threads
    PRIVATE cobsp_transport_fastdds cobsp_transport_cyclone)
  cobsp_configure_target(cobsp_transport)
endif()
