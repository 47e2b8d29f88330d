# The simulator: worlds, robots, sensors, scenario files, passive runs,
# Monte Carlo, outputs and plots. Builds on the estimation core; no DDS.
add_library(cobsp_sim
  cobsp_sim/world.cpp
  cobsp_sim/sensors.cpp
  cobsp_sim/scenario.cpp
  cobsp_sim/passive_run.cpp
  cobsp_sim/closed_loop.cpp
  cobsp_sim/sensor_simulator.cpp
  cobsp_sim/planner.cpp
  cobsp_sim/monte_carlo.cpp
  cobsp_sim/svg_plot.cpp
  cobsp_sim/report.cpp)
target_include_directories(cobsp_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cobsp_sim PUBLIC cobsp_estimation cobsp_motion cobsp_planning nlohmann_json::nlohmann_json)
cobsp_configure_target(cobsp_sim)
