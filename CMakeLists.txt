cmake_minimum_required(VERSION 3.25)
project(cobsp VERSION 0.1.0 LANGUAGES C CXX)

# Cooperative belief space planning: see README.md and docs/.

option(COBSP_WITH_DDS "Build the DDS transport, the IDL types and the services" ON)
option(COBSP_WARNINGS_AS_ERRORS "Treat warnings in cobsp's own code as errors" OFF)
option(COBSP_BUILD_TESTS "Build the tests" ON)
option(COBSP_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(COBSP_SANITIZE "Build with AddressSanitizer and UBSan" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

if(COBSP_BUILD_TESTS)
  enable_testing()  # before any add_test in the subdirectories
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(CobspTargets)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(CHOLMOD REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# OMPL 1.5's config lists Boost libraries and ODE beside libompl; only
# libompl is linked (its own runtime dependencies come with it), so their
# -dev packages are not needed.
find_package(ompl 1.5 REQUIRED)
list(FILTER OMPL_LIBRARIES INCLUDE REGEX "libompl")
add_library(cobsp_ompl INTERFACE IMPORTED)
target_include_directories(cobsp_ompl SYSTEM INTERFACE ${OMPL_INCLUDE_DIRS})
target_link_libraries(cobsp_ompl INTERFACE ${OMPL_LIBRARIES})

if(COBSP_WITH_DDS)
  find_package(fastcdr REQUIRED)
  find_package(fastrtps REQUIRED)
  find_package(CycloneDDS REQUIRED)
  find_program(COBSP_FASTDDSGEN fastddsgen REQUIRED)
  add_subdirectory(idl)
endif()

add_subdirectory(common)
add_subdirectory(sim)
add_subdirectory(tools)

if(COBSP_WITH_DDS)
  add_subdirectory(services)
endif()

if(COBSP_BUILD_TESTS)
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

if(COBSP_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
