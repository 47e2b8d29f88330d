// `cobsp sim` / cobsp-sim, and `cobsp run` with a runner over DDS:
// SCENARIO.json [--variant NAME | --all-variants] [--runs N | --ci]
//           [--plan METHOD]... [--duration S] [--replan S] [--batch] [--threads N]
//           [--exhaustive] [--check-naive] [--out DIR]
// Runs a scenario file's Monte Carlo and writes CSV, JSON and SVG plots per
// variant into DIR/<variant>, and the variants side by side into
// DIR/compare_*.svg; prints the summaries as JSON. Without --plan the runs
// are passive (the file's fixed paths); with --plan they are closed loop
// (sim/cobsp_sim/closed_loop.hpp), one set per method, into
// DIR/<variant>/<method>, with each run's plans in plans_NNN.json, and a
// table of the strategic robots' outcomes is printed last. --ci uses the
// file's reduced ci_runs count; --batch solves in batch at every keyframe
// whatever the file says; --threads sets the planner's threads (default:
// the machine's; the plans are the same for any count, only faster);
// --exhaustive evaluates every combination of a team plan instead of the
// certified search (the same choices; plans.json then lists all of them);
// --check-naive also decides every team plan by exhaustive search on the
// naive evaluator and compares (ClosedLoopOptions::check_against_naive: slow;
// the verdicts per method in the summary; a wrong decision, or a check that
// could not be made, is reported as a failure).
// Exit code 0, 1 when a run failed, 2 for bad arguments or a scenario file
// that cannot be read (the error names the file and the field).
#include "sim_command.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "cobsp_sim/closed_loop.hpp"
#include "cobsp_sim/report.hpp"
#include "core/allocator.hpp"
#include "core/parallel.hpp"
#include "graph/dense_kernels.hpp"

namespace {

using namespace cobsp;

int usage(const char* program) {
  std::fprintf(stderr,
               "usage: %s SCENARIO.json [--variant NAME | --all-variants] [--runs N | --ci] "
               "[--plan METHOD]... [--duration S] [--replan S] [--batch] [--threads N] "
               "[--exhaustive] [--check-naive] [--out DIR]\n"
               "  METHOD: Shortest-Path, BSP, BSP-Calib (one robot), BSP-MR, Expendable-MR\n",
               program);
  return 2;
}

}  // namespace

namespace cobsp::tools {

ClosedLoopRunner in_memory_runner() {
  return [](const sim::Scenario& scenario, const sim::World& world, std::uint64_t seed,
            const sim::ClosedLoopOptions& options,
            const sim::Progress& progress) -> Result<ClosedLoopRun> {
    auto run = sim::run_closed_loop(scenario, world, seed, options, progress);
    if (!run) return run.status();
    ClosedLoopRun out{std::move(run->run), nlohmann::json::array()};
    for (const sim::PlanRecord& p : run->plans) out.plans.push_back(sim::plan_record_json(p));
    return out;
  };
}

int sim_command(int argc, char** argv, const char* program, const ClosedLoopRunner& runner) {
  if (cobsp::Status s = cobsp::keep_large_allocations_on_heap(); !s) {
    std::fprintf(stderr, "warning: %s (runs slower)\n", s.message().c_str());
  }
  std::string path, out = "sim_results";
  std::vector<std::string> variants;
  bool all = false, ci = false;
  int runs = 0;
  std::vector<planning::PlanningMethod> methods;
  double duration = 0, replan = 0;
  bool batch = false, exhaustive = false, check_naive = false;
  int threads = hardware_threads();
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--variant" && i + 1 < argc) {
      variants.emplace_back(argv[++i]);
    } else if (a == "--all-variants") {
      all = true;
    } else if (a == "--runs" && i + 1 < argc) {
      runs = std::atoi(argv[++i]);
      if (runs < 1) return usage(program);
    } else if (a == "--plan" && i + 1 < argc) {
      auto m = planning::planning_method_from_string(argv[++i]);
      if (!m) {
        std::fprintf(stderr, "%s: %s\n", program, m.status().message().c_str());
        return 2;
      }
      methods.push_back(*m);
    } else if (a == "--duration" && i + 1 < argc) {
      duration = std::atof(argv[++i]);
      if (!(duration > 0)) return usage(program);
    } else if (a == "--replan" && i + 1 < argc) {
      replan = std::atof(argv[++i]);
      if (!(replan > 0)) return usage(program);
    } else if (a == "--threads" && i + 1 < argc) {
      threads = std::atoi(argv[++i]);
      if (threads < 1) return usage(program);
    } else if (a == "--batch") {
      batch = true;
    } else if (a == "--exhaustive") {
      exhaustive = true;
    } else if (a == "--check-naive") {
      check_naive = true;
    } else if (a == "--ci") {
      ci = true;
    } else if (a == "--out" && i + 1 < argc) {
      out = argv[++i];
    } else if (path.empty() && a.rfind("--", 0) != 0) {
      path = a;
    } else {
      return usage(program);
    }
  }
  if (path.empty()) return usage(program);
  auto base = sim::load_scenario(path);
  if (!base) {  // a file that cannot be read or a field that is wrong: bad input
    std::fprintf(stderr, "%s: %s\n", program, base.status().to_string().c_str());
    return 2;
  }
  if (all) variants = base->variants;
  std::fprintf(stderr, "%s: dense kernels: %s\n", program,
               graph::dense_kernels_description().c_str());
  if (variants.empty()) variants.emplace_back("");
  nlohmann::json summaries = nlohmann::json::array();
  std::vector<sim::MonteCarloResult> results;
  std::vector<std::string> labels, table, failures;
  results.reserve(variants.size() * std::max<std::size_t>(1, methods.size()));
  for (const std::string& v : variants) {
    auto scenario = v.empty() ? base : sim::with_variant(*base, v);
    if (!scenario) {
      std::fprintf(stderr, "%s: %s\n", program, scenario.status().to_string().c_str());
      return 2;
    }
    auto world = sim::generate_world(scenario->world, scenario->seed);
    if (!world) {
      std::fprintf(stderr, "%s: %s: %s\n", program, path.c_str(),
                   world.status().to_string().c_str());
      return 1;
    }
    // Closed loop: the file's planning.duration_s unless --duration says.
    if (!methods.empty() && scenario->planning.duration) {
      scenario->duration = *scenario->planning.duration;
    }
    if (duration > 0) scenario->duration = duration;
    if (batch) scenario->estimator.incremental = false;
    const int n = runs > 0 ? runs : (ci ? scenario->ci_runs : scenario->monte_carlo_runs);
    const std::string label = v.empty() ? "base" : v;
    if (!methods.empty()) {
      for (planning::PlanningMethod method : methods) {
        sim::ClosedLoopOptions options = sim::closed_loop_options(*scenario, method);
        if (replan > 0) options.replan_period = replan;
        options.decision.threads = std::min(threads, planning::DecisionOptions::kMaxThreads);
        if (exhaustive) options.decision.certified = false;
        options.check_against_naive = check_naive;
        const std::string name = label + "/" + planning::to_string(method);
        std::vector<sim::RunResult> runs_done;
        nlohmann::json plans = nlohmann::json::array();
        const std::string dir = out + "/" + name;
        for (int i = 0; i < n; ++i) {
          auto run = runner(
              *scenario, *world, sim::run_seed(*scenario, i), options, [&](int done, int total) {
                std::fprintf(stderr, "\r%s / %s: run %d of %d, keyframe %d of %d   ",
                             scenario->name.c_str(), name.c_str(), i + 1, n, done, total);
              });
          if (!run) {  // reported in the table; the other runs and methods go on
            std::fprintf(stderr, "\ncobsp-sim: %s run %d: %s\n", name.c_str(), i,
                         run.status().to_string().c_str());
            failures.push_back(name + " run " + std::to_string(i) + ": " + run.status().message());
            continue;
          }
          plans.push_back(std::move(run->plans));
          runs_done.push_back(std::move(run->run));
        }
        std::fprintf(stderr, "\n");
        if (runs_done.empty()) continue;
        sim::MonteCarloResult mc = sim::summarize_runs(std::move(runs_done));
        if (Status s = sim::write_outputs(*scenario, *world, mc, dir); !s) {
          std::fprintf(stderr, "%s: %s\n", program, s.to_string().c_str());
          return 1;
        }
        std::ofstream(dir + "/plans.json") << plans.dump(1) << "\n";
        nlohmann::json summary = sim::summarize(*scenario, mc);
        summary["output"] = dir;
        summary["method"] = planning::to_string(method);
        summary["dense_kernels"] = graph::dense_kernels_description();
        if (check_naive) {
          nlohmann::json verdicts = nlohmann::json::object();
          for (const auto& run_plans : plans) {
            for (const auto& p : run_plans) {
              if (!p.contains("naive_check")) continue;
              const std::string v = p["naive_check"]["verdict"];
              verdicts[v] = verdicts.value(v, 0) + 1;
              const std::string at = std::to_string(p["keyframe"].get<int>());
              if (v == planning::to_string(planning::DecisionAgreement::Verdict::kDecisionWrong)) {
                failures.push_back(name + ": the plan at keyframe " + at +
                                   " is worse than the naive exhaustive search's");
              } else if (v == "error") {
                failures.push_back(name + ": the naive check at keyframe " + at + ": " +
                                   p["naive_check"]["error"].get<std::string>());
              }
            }
          }
          summary["naive_check"] = verdicts;
        }
        summaries.push_back(summary);
        // The strategic robots at their goal: path flown, position sigma and error.
        for (const sim::RobotScenario& r : scenario->robots) {
          if (r.role != sim::RobotRole::kStrategic) continue;
          double len = 0, sigma = 0, error = 0, bias = 0;
          int arrived = 0;
          // Keyframes on the way to the goal that saw a known region's
          // landmarks (which region a route really used, whatever its
          // family's name): known observations with the region within the
          // camera's ground footprint (its half-diagonal) of the robot.
          std::vector<double> over(scenario->world.regions.size(), 0.0);
          const auto& cam = r.camera.intrinsics_extrinsics;
          const double reach = r.motion.altitude * std::hypot(0.5 * r.camera.width / cam.fx,
                                                              0.5 * r.camera.height / cam.fy);
          for (const sim::RunResult& run : mc.runs) {
            for (std::size_t pi = 0; pi < run.paths.size(); ++pi) {
              const sim::RobotPath& path = run.paths[pi];
              if (path.robot != r.id || path.goal_keyframe < 0) continue;
              for (const sim::KeyframeRecord& rec : run.records) {
                if (rec.robot == r.id && rec.keyframe == path.goal_keyframe) {
                  sigma += std::sqrt(rec.P_position.trace() / 3);
                  error += (rec.p_est - rec.p_true).norm();
                  bias += std::sqrt(rec.P_bias.trace() / 3) / sim::kMilliG;
                }
              }
              len += path.length_to_goal;
              ++arrived;
              for (const sim::KeyframeRecord& rec : run.records) {
                if (rec.robot != r.id || rec.keyframe > path.goal_keyframe ||
                    rec.known_observations == 0) {
                  continue;
                }
                for (std::size_t g = 0; g < over.size(); ++g) {
                  sim::Rect near = scenario->world.regions[g].area;
                  near.x_min -= reach, near.y_min -= reach, near.x_max += reach,
                      near.y_max += reach;
                  over[g] += scenario->world.regions[g].kind == sim::RegionKind::kKnown &&
                             near.contains(rec.p_true.x(), rec.p_true.y());
                }
              }
            }
          }
          char line[256];
          const int done = static_cast<int>(mc.runs.size());
          std::snprintf(
              line, sizeof line,
              "%-34s robot %u  arrived %d/%d  path %7.0f m  sigma %7.2f m  error %7.2f m  "
              "accel-bias sigma %6.3f mg",
              name.c_str(), r.id, arrived, done, arrived ? len / arrived : 0.0,
              arrived ? sigma / arrived : 0.0, arrived ? error / arrived : 0.0,
              arrived ? bias / arrived : 0.0);
          std::string row = line;
          for (std::size_t g = 0; g < over.size(); ++g) {
            if (scenario->world.regions[g].kind != sim::RegionKind::kKnown) continue;
            std::snprintf(line, sizeof line, "  saw %s %.1f kf",
                          scenario->world.regions[g].name.c_str(),
                          arrived ? over[g] / arrived : 0.0);
            row += line;
          }
          table.push_back(row);
        }
        results.push_back(std::move(mc));
        labels.push_back(name);
      }
      continue;
    }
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
      std::fprintf(stderr, "%s: %s\n", program, s.to_string().c_str());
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
      std::fprintf(stderr, "%s: %s\n", program, s.to_string().c_str());
      return 1;
    }
  }
  std::printf("%s\n", summaries.dump(2).c_str());
  if (!table.empty()) {
    std::printf("\nclosed loop, strategic robots at their goal (mean over runs that arrived):\n");
    for (const std::string& line : table) std::printf("  %s\n", line.c_str());
  }
  for (const std::string& f : failures) std::printf("  FAILED %s\n", f.c_str());
  return failures.empty() ? 0 : 1;
}

}  // namespace cobsp::tools
