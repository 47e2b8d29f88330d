// cobsp-reference: `cobsp reference` as its own executable.
#include "reference_command.hpp"

int main(int argc, char** argv) { return cobsp::tools::reference_command(argc, argv); }
