// cobsp-sim SCENARIO.json [--variant NAME | --all-variants] [--runs N | --ci]
//           [--out DIR]
// Runs a scenario file's passive Monte Carlo (fixed paths, no planning) and
// writes CSV, JSON and SVG plots per variant into DIR/<variant>, and the
// variants side by side into DIR/compare_*.svg; prints the summaries as
// JSON. --ci uses the file's reduced ci_runs count.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "cobsp_sim/report.hpp"

namespace {

using namespace cobsp;

int usage() {
  std::fprintf(stderr,
               "usage: cobsp-sim SCENARIO.json [--variant NAME | --all-variants] [--runs N | --ci] "
               "[--out DIR]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string path, out = "sim_results";
  std::vector<std::string> variants;
  bool all = false, ci = false;
  int runs = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--variant" && i + 1 < argc) {
      variants.emplace_back(argv[++i]);
    } else if (a == "--all-variants") {
      all = true;
    } else if (a == "--runs" && i + 1 < argc) {
      runs = std::atoi(argv[++i]);
      if (runs < 1) return usage();
    } else if (a == "--ci") {
      ci = true;
    } else if (a == "--out" && i + 1 < argc) {
      out = argv[++i];
    } else if (path.empty() && a.rfind("--", 0) != 0) {
      path = a;
    } else {
      return usage();
    }
  }
  if (path.empty()) return usage();
  auto base = sim::load_scenario(path);
  if (!base) {
    std::fprintf(stderr, "cobsp-sim: %s\n", base.status().to_string().c_str());
    return 1;
  }
  if (all) variants = base->variants;
  if (variants.empty()) variants.emplace_back("");
  nlohmann::json summaries = nlohmann::json::array();
  std::vector<sim::MonteCarloResult> results;
  std::vector<std::string> labels;
  results.reserve(variants.size());
  for (const std::string& v : variants) {
    auto scenario = v.empty() ? base : sim::with_variant(*base, v);
    if (!scenario) {
      std::fprintf(stderr, "cobsp-sim: %s\n", scenario.status().to_string().c_str());
      return 1;
    }
    auto world = sim::generate_world(scenario->world, scenario->seed);
    if (!world) {
      std::fprintf(stderr, "cobsp-sim: %s: %s\n", path.c_str(), world.status().to_string().c_str());
      return 1;
    }
    const int n = runs > 0 ? runs : (ci ? scenario->ci_runs : scenario->monte_carlo_runs);
    const std::string label = v.empty() ? "base" : v;
    auto mc = sim::run_monte_carlo(*scenario, *world, n, [&](int done, int total) {
      std::fprintf(stderr, "\r%s / %s: keyframe %d of %d (%d runs)   ", scenario->name.c_str(),
                   label.c_str(), done, total, n);
      if (done == total) std::fprintf(stderr, "\n");
    });
    if (!mc) {
      std::fprintf(stderr, "\ncobsp-sim: %s\n", mc.status().to_string().c_str());
      return 1;
    }
    const std::string dir = out + "/" + label;
    if (Status s = sim::write_outputs(*scenario, *world, *mc, dir); !s) {
      std::fprintf(stderr, "cobsp-sim: %s\n", s.to_string().c_str());
      return 1;
    }
    nlohmann::json summary = sim::summarize(*scenario, *mc);
    summary["output"] = dir;
    summaries.push_back(summary);
    results.push_back(std::move(*mc));
    labels.push_back(label);
  }
  if (results.size() > 1) {
    std::vector<sim::VariantResult> compared;
    for (std::size_t i = 0; i < results.size(); ++i) compared.push_back({labels[i], &results[i]});
    // Robots of the base scenario; a variant may lack one (it is skipped).
    if (Status s = sim::write_variant_comparison(*base, compared, out); !s) {
      std::fprintf(stderr, "cobsp-sim: %s\n", s.to_string().c_str());
      return 1;
    }
  }
  std::printf("%s\n", summaries.dump(2).c_str());
  return 0;
}
