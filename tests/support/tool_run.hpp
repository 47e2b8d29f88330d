// Runs one of cobsp's command-line tools as a child process and returns its
// exit code and the JSON it printed first on stdout, so that a tool test
// checks both (ctest's output regexes ignore the exit code).
#pragma once

#include <chrono>
#include <iterator>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "core/child_process.hpp"

namespace cobsp::testing {

struct ToolRun {
  int exit_code = -1;  // -1: did not start or did not end in time
  std::string stdout_text;
  nlohmann::json json;  // the first JSON value on stdout (null if none)
  std::string rest;     // what stdout holds after it
};

// With merge_stderr the tool's stderr is read too (into stdout_text).
inline ToolRun run_tool(const std::vector<std::string>& argv,
                        std::chrono::seconds timeout = std::chrono::seconds(1200),
                        bool merge_stderr = false) {
  ToolRun run;
  ChildProcess child(argv, merge_stderr);
  if (!child.started()) return run;
  run.exit_code = child.wait_exit(timeout).value_or(-1);
  run.stdout_text = child.output();
  std::istringstream in(run.stdout_text);
  try {
    in >> run.json;  // one value; the tools may print a table after it
  } catch (const nlohmann::json::exception&) {
    run.json = nullptr;
    return run;
  }
  run.rest.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return run;
}

// A number at a JSON pointer ("/gtsam/max_position_diff_m"), or NaN when it
// is missing or not a number, so that a comparison with it fails.
inline double number_at(const nlohmann::json& j, const std::string& pointer) {
  const nlohmann::json::json_pointer p(pointer);
  if (!j.contains(p) || !j.at(p).is_number()) return std::numeric_limits<double>::quiet_NaN();
  return j.at(p).get<double>();
}

}  // namespace cobsp::testing
