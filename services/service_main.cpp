#include "service_main.hpp"

#include <signal.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <map>

#include "cobsp_sim/monte_carlo.hpp"
#include "cobsp_sim/report.hpp"
#include "dds_team.hpp"
#include "graph/dense_kernels.hpp"
#include "team_services.hpp"

namespace cobsp::services {
namespace {

std::string full_precision(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

struct ServiceArgs {
  std::string file, variant, run_id, backend = "fastdds", method, journal, out;
  std::vector<std::string> team_hosts;  // empty: localhost only
  std::uint64_t seed = 0;               // with has_seed; else run_seed(scenario, run)
  double duration = 0;                  // s; 0: the file's closed-loop duration
  double replan = 0;                    // s; 0: the file's
  bool batch = false, has_seed = false, live = false;
  int run = 0, threads = 1, domain = 0, robot = 0, incarnation = 0;
};

Result<ServiceArgs> parse(int argc, char** argv) {
  ServiceArgs a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    const bool value = i + 1 < argc;
    if (k == "--variant" && value) {
      a.variant = argv[++i];
    } else if (k == "--seed" && value) {
      a.seed = std::strtoull(argv[++i], nullptr, 10);
      a.has_seed = true;
    } else if (k == "--run" && value) {
      a.run = std::atoi(argv[++i]);
    } else if (k == "--out" && value) {
      a.out = argv[++i];
    } else if (k == "--duration" && value) {
      a.duration = std::strtod(argv[++i], nullptr);
    } else if (k == "--replan" && value) {
      a.replan = std::strtod(argv[++i], nullptr);
    } else if (k == "--threads" && value) {
      a.threads = std::atoi(argv[++i]);
    } else if (k == "--method" && value) {
      a.method = argv[++i];
    } else if (k == "--run-id" && value) {
      a.run_id = argv[++i];
    } else if (k == "--domain" && value) {
      a.domain = std::atoi(argv[++i]);
    } else if (k == "--backend" && value) {
      a.backend = argv[++i];
    } else if (k == "--journal" && value) {
      a.journal = argv[++i];
    } else if (k == "--incarnation" && value) {
      a.incarnation = std::atoi(argv[++i]);
    } else if (k == "--robot" && value) {
      a.robot = std::atoi(argv[++i]);
    } else if (k == "--team-hosts" && value) {
      auto hosts = transport::parse_address_list(argv[++i]);
      if (!hosts) return hosts.status().with_context("--team-hosts");
      a.team_hosts = std::move(*hosts);
    } else if (k == "--batch") {
      a.batch = true;
    } else if (k == "--live") {
      a.live = true;
    } else if (a.file.empty() && k.rfind("--", 0) != 0) {
      a.file = k;
    } else {
      return invalid_argument("unknown or incomplete argument '" + k + "'");
    }
  }
  if (a.file.empty() || a.duration < 0 || a.replan < 0 || a.run < 0 || a.run_id.empty() ||
      a.domain < 0 || a.domain > 232) {
    return invalid_argument(
        "FILE and --run-id are needed; --duration, --replan >= 0, --run >= 0, --domain 0..232");
  }
  return a;
}

struct Launch {
  sim::Scenario scenario;
  sim::World world;
  std::uint64_t seed = 0;
  TeamTopics topics;
  transport::ParticipantOptions participant;
};

Result<Launch> launch(const ServiceArgs& a, const std::string& name) {
  auto base = sim::load_scenario(a.file);
  if (!base) return base.status();
  auto scenario = a.variant.empty() ? base : sim::with_variant(*base, a.variant);
  if (!scenario) return scenario.status();
  // As `cobsp sim` and `cobsp run` resolve them.
  if (scenario->planning.duration) scenario->duration = *scenario->planning.duration;
  if (a.duration > 0) scenario->duration = a.duration;
  if (a.batch) scenario->estimator.incremental = false;
  auto world = sim::generate_world(scenario->world, scenario->seed);
  if (!world) return world.status();
  auto topics = team_topics(a.run_id);
  if (!topics) return topics.status();
  auto backend = transport::parse_backend(a.backend);
  if (!backend) return backend.status();
  const std::uint64_t seed = a.has_seed ? a.seed : sim::run_seed(*scenario, a.run);
  Launch l{std::move(*scenario), std::move(*world), seed, *topics, {}};
  l.participant.backend = *backend;
  l.participant.domain_id = static_cast<std::uint32_t>(a.domain);
  l.participant.name = name;
  if (!a.team_hosts.empty()) {
    auto network = transport::unicast_peers_scope(a.team_hosts);
    if (!network) return network.status().with_context("--team-hosts");
    l.participant.network = *network;
  }
  return l;
}

// Blocks SIGTERM and SIGINT in every thread (call before any starts).
sigset_t block_stop_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  return set;
}

// Until a stop signal (0) or the service's error (1).
int serve(Service& service, const sigset_t& stop, const char* program) {
  const timespec tick{0, 100'000'000};
  while (sigtimedwait(&stop, nullptr, &tick) < 0) {
    if (Status s = service.error(); !s) {
      std::fprintf(stderr, "%s: %s\n", program, s.to_string().c_str());
      return 1;
    }
  }
  service.stop();
  return 0;
}

sim::ClosedLoopOptions loop_options(const ServiceArgs& a, const sim::Scenario& scenario,
                                    planning::PlanningMethod method) {
  sim::ClosedLoopOptions options = sim::closed_loop_options(scenario, method);
  if (a.replan > 0) options.replan_period = a.replan;
  options.decision.threads = std::clamp(a.threads, 1, planning::DecisionOptions::kMaxThreads);
  options.live = a.live;
  return options;
}

int fail(const char* program, const Status& s, int code) {
  std::fprintf(stderr, "%s: %s\n", program, s.to_string().c_str());
  return code;
}

}  // namespace

int estimator_main(int argc, char** argv) {
  const char* program = "cobsp-estimator";
  const sigset_t stop = block_stop_signals();
  auto a = parse(argc, argv);
  if (!a) return fail(program, a.status(), 2);
  if (a->robot < 1) return fail(program, invalid_argument("--robot N (>= 1) is needed"), 2);
  auto l = launch(*a, "cobsp-estimator-" + std::to_string(a->robot));
  if (!l) return fail(program, l.status(), 2);
  auto participant = transport::Participant::create(l->participant);
  if (!participant) return fail(program, participant.status(), 1);
  auto service = EstimatorService::start(
      std::move(*participant), l->topics, static_cast<std::uint32_t>(a->robot),
      sim::team_replica_options(l->scenario, l->world, l->seed, a->live), a->journal,
      static_cast<std::uint32_t>(std::max(a->incarnation, 0)));
  if (!service) return fail(program, service.status(), 1);
  return serve(**service, stop, program);
}

int planner_main(int argc, char** argv) {
  const char* program = "cobsp-planner";
  const sigset_t stop = block_stop_signals();
  auto a = parse(argc, argv);
  if (!a) return fail(program, a.status(), 2);
  auto method = planning::planning_method_from_string(a->method);
  if (!method) return fail(program, method.status(), 2);
  auto l = launch(*a, "cobsp-planner");
  if (!l) return fail(program, l.status(), 2);
  const sim::ClosedLoopOptions options = loop_options(*a, l->scenario, *method);
  auto participant = transport::Participant::create(l->participant);
  if (!participant) return fail(program, participant.status(), 1);
  auto service = PlannerService::start(std::move(*participant), l->topics, l->scenario, l->world,
                                       l->seed, options);
  if (!service) return fail(program, service.status(), 1);
  std::fprintf(stderr, "%s: dense kernels: %s\n", program,
               graph::dense_kernels_description().c_str());
  return serve(**service, stop, program);
}

int sensors_main(int argc, char** argv) {
  const char* program = "cobsp-sensors";
  auto a = parse(argc, argv);
  if (!a) return fail(program, a.status(), 2);
  if (a->out.empty()) return fail(program, invalid_argument("--out DIR is needed"), 2);
  auto method = planning::planning_method_from_string(a->method);
  if (!method) return fail(program, method.status(), 2);
  auto l = launch(*a, "cobsp-sensors");
  if (!l) return fail(program, l.status(), 2);
  const sim::ClosedLoopOptions options = loop_options(*a, l->scenario, *method);
  DdsTeamOptions dds;
  dds.attach = true;
  dds.sensors = l->participant.backend;
  dds.domain_id = l->participant.domain_id;
  dds.run_id = a->run_id;
  dds.team_hosts = a->team_hosts;
  std::fprintf(stderr, "%s: run %s: waiting for the estimators of %zu robots and the planner\n",
               program, a->run_id.c_str(), l->scenario.robots.size());
  auto team = run_team_over_dds(l->scenario, l->world, l->seed, options, dds, [&](int k, int n) {
    std::fprintf(stderr, "\r%s: run %s: keyframe %d of %d   ", program, a->run_id.c_str(), k, n);
  });
  std::fprintf(stderr, "\n");
  if (!team) return fail(program, team.status(), 1);
  std::fprintf(stderr, "%s: transport counters: %s\n", program,
               counters_json(team->counters, team->run).dump().c_str());
  const sim::MonteCarloResult mc = sim::summarize_runs({team->run});
  if (Status s = sim::write_outputs(l->scenario, l->world, mc, a->out); !s) {
    return fail(program, s, 1);
  }
  nlohmann::json plans = nlohmann::json::array();
  plans.push_back(nlohmann::json(team->plans));
  std::ofstream(a->out + "/plans.json") << plans.dump(1) << "\n";
  nlohmann::json summary = sim::summarize(l->scenario, mc);
  summary["output"] = a->out;
  summary["method"] = planning::to_string(*method);
  std::printf("%s\n", summary.dump(2).c_str());
  return 0;
}

std::vector<std::string> service_arguments(const sim::Scenario& scenario, std::uint64_t seed,
                                           const sim::ClosedLoopOptions& options) {
  std::vector<std::string> a{scenario.file, "--seed", std::to_string(seed), "--duration",
                             full_precision(scenario.duration)};
  if (!scenario.variant.empty()) a.insert(a.end(), {"--variant", scenario.variant});
  if (!scenario.estimator.incremental) a.push_back("--batch");
  a.insert(a.end(), {"--method", planning::to_string(options.method), "--replan",
                     full_precision(options.replan_period), "--threads",
                     std::to_string(options.decision.threads)});
  if (options.live) a.push_back("--live");
  return a;
}

}  // namespace cobsp::services
