// Compares the output directories of two closed-loop runs of the tools
// (`cobsp sim`, `cobsp run`): every CSV, SVG and summary byte for byte,
// plans.json but the fields that record wall-clock time.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace cobsp::testing {

inline std::string file_contents(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline nlohmann::json plans_without_wall_clock(nlohmann::json plans) {
  for (nlohmann::json& run : plans) {
    for (nlohmann::json& p : run) {
      for (const char* k : {"seconds", "setup_seconds", "search_seconds"}) p.erase(k);
    }
  }
  return plans;
}

// The printed summaries without their run time and output directory.
inline nlohmann::json summaries_without_times(nlohmann::json summaries) {
  for (nlohmann::json& s : summaries) {
    s.erase("seconds");
    s.erase("output");
  }
  return summaries;
}

// Every file under `expected` is in `actual` with the same contents; returns
// how many were compared.
inline int expect_same_outputs(const std::filesystem::path& expected,
                               const std::filesystem::path& actual) {
  namespace fs = std::filesystem;
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(expected)) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), expected);
    if (!fs::exists(actual / rel)) {
      ADD_FAILURE() << rel << " is missing from " << actual;
      continue;
    }
    if (rel.filename() == "plans.json") {
      EXPECT_EQ(plans_without_wall_clock(nlohmann::json::parse(file_contents(e.path()))),
                plans_without_wall_clock(nlohmann::json::parse(file_contents(actual / rel))))
          << rel;
    } else {
      EXPECT_EQ(file_contents(e.path()), file_contents(actual / rel)) << rel;
    }
    ++files;
  }
  return files;
}

}  // namespace cobsp::testing
