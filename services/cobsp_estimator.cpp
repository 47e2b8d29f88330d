// cobsp-estimator: one robot's estimator service (services/service_main.hpp).
#include "service_main.hpp"

int main(int argc, char** argv) { return cobsp::services::estimator_main(argc, argv); }
