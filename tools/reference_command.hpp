// The reference command (`cobsp reference`, cobsp-reference): cobsp's
// estimator on a folder in the reference format; returns the exit code.
#pragma once

namespace cobsp::tools {

int reference_command(int argc, char** argv);

}  // namespace cobsp::tools
