// cobsp-sim: `cobsp sim` as its own executable (tools/sim_command.hpp).
#include "sim_command.hpp"

int main(int argc, char** argv) {
  return cobsp::tools::sim_command(argc, argv, "cobsp-sim", cobsp::tools::in_memory_runner());
}
