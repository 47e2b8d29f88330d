// cobsp-sensors: the sensor simulator and recorder of one run, attached to
// services started elsewhere (services/service_main.hpp).
#include "service_main.hpp"

int main(int argc, char** argv) { return cobsp::services::sensors_main(argc, argv); }
