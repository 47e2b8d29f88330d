// cobsp-planner: the planner service (services/service_main.hpp).
#include "service_main.hpp"

int main(int argc, char** argv) { return cobsp::services::planner_main(argc, argv); }
