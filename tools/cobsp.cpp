// cobsp COMMAND ...: one entry for the tools.
//   cobsp run FILE --plan METHOD... [--variant V | --all-variants] [--runs N | --ci]
//             [--backend fastdds|cyclone|mixed] [--domain N] [--processes [--journal DIR]]
//             [--out DIR] ...
//       a whole team over DDS (an estimator service per robot, the planner
//       service, the sensor simulator, each with its own participant, in
//       lockstep; services/dds_team.hpp), in one process or, with
//       --processes, the estimators and the planner each in its own
//       (cobsp-estimator, cobsp-planner, next to cobsp; with --journal each
//       estimator journals its batches in DIR, one journal per run: use a
//       new DIR per run), with the outputs of
//       `cobsp sim`; "mixed": the estimators on Fast DDS, the planner and the
//       sensors on Cyclone DDS. Traffic stays on this host unless
//       --team-hosts A,B,C lists the team's hosts (every host once, this
//       one included): each participant binds to its host's address of the
//       list and discovers the others by unicast. --launch NODE=PREFIX
//       (NODE: a robot id or "planner"; PREFIX: words split at spaces, e.g.
//       "ip netns exec host2" or "ssh robot2") starts that service through
//       the prefix (with --processes). After each run a line on stderr gives
//       the transport's counters as JSON. --run-id ID names the first run's
//       topics (cobsp/ID/...; the next runs ID_1, ID_2, ...), for
//       `cobsp status`; each run's id is printed when it starts. --live
//       runs on the sensor clock instead of lockstep (keyframe k sent at
//       its sensor time, --speed X times real time; replicas fuse batches
//       as they arrive; a robot without a belief for 3 keyframes of
//       message time is reported stale, the others go on); its results
//       depend on timing and are not the closed loop's bit for bit.
//   cobsp status --run-id ID [--domain N] [--backend fastdds|cyclone]
//                [--team-hosts A,B,..] [--for S]
//       watches a running team for S seconds (default 5) from a participant
//       of its own and prints its status as JSON (services/team_status.hpp):
//       members, per robot batches, beliefs, last keyframe, digest, rate;
//       the planner's decisions; refused samples. Exit 1 when no robot of
//       that run was seen.
//   cobsp echo TOPIC --run-id ID [--robot N] [--count K] [--for S] [...]
//       every sample of a team topic (sensors, measurements, belief,
//       decisions, repair, truth), the durable history first, one JSON line each, every
//       field (services/message_json.hpp), until K samples, S seconds or
//       Ctrl-C; options as `cobsp status`.
//   cobsp wire PCAP... [--per N] [--steady-after S]
//       bytes on the wire in packet captures (tcpdump's pcap files), split
//       into discovery, data and reliability traffic and per topic
//       (tools/rtps_capture.hpp), as JSON; --per N also divides each by N
//       (e.g. robots x keyframes); --steady-after S also splits what was
//       sent from S seconds after the captures' first datagram to the end
//       (the steady state, without start-up), with its shares of data.
//   cobsp sim FILE ...        the same scenarios in memory (as cobsp-sim)
//   cobsp reference DIR ...   the estimator on reference data (as cobsp-reference)
// Exit codes as the commands': 0, 1 when a run failed, 2 for bad arguments.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "dds_team.hpp"
#include "reference_command.hpp"
#include "rtps_capture.hpp"
#include "sim_command.hpp"
#include "team_services.hpp"
#include "team_status.hpp"

namespace {

using namespace cobsp;

int fail_usage(const std::string& message) {
  std::fprintf(stderr, "%s\n", message.c_str());
  return 2;
}

// "planner=ip netns exec h2" or "2=ssh robot2" -> (node, prefix words).
Result<std::pair<std::uint32_t, std::vector<std::string>>> launch_prefix(const std::string& arg) {
  const std::size_t eq = arg.find('=');
  if (eq == std::string::npos || eq == 0) {
    return invalid_argument("'" + arg + "' is not NODE=PREFIX");
  }
  const std::string node = arg.substr(0, eq);
  std::uint32_t id = 0;
  if (node != "planner") {
    char* end = nullptr;
    const unsigned long v = std::strtoul(node.c_str(), &end, 10);
    if (*end != '\0' || v < 1 || v > 1000) {
      return invalid_argument("node '" + node + "' is neither a robot id nor 'planner'");
    }
    id = static_cast<std::uint32_t>(v);
  }
  std::vector<std::string> words;
  std::istringstream in(arg.substr(eq + 1));
  for (std::string w; in >> w;) words.push_back(w);
  if (words.empty()) return invalid_argument("the prefix of node '" + node + "' is empty");
  return std::make_pair(id, std::move(words));
}

// The options `cobsp status` and `cobsp echo` share: which team, where.
// Returns 1 when argv[i] (and its value) was one, 0 when not, -1 (with
// `error`) when it was wrong.
int observer_option(int argc, char** argv, int& i, std::string& run_id,
                    transport::ParticipantOptions& p, std::string& error) {
  const std::string a = argv[i];
  if (i + 1 >= argc) return 0;
  if (a == "--run-id") {
    run_id = argv[++i];
  } else if (a == "--domain") {
    const int d = std::atoi(argv[++i]);
    if (d < 0 || d > 232) return error = "--domain must be 0..232", -1;
    p.domain_id = static_cast<std::uint32_t>(d);
  } else if (a == "--backend") {
    const std::string b = argv[++i];
    auto backend = transport::parse_backend(b == "cyclone" ? "cyclonedds" : b);
    if (!backend) return error = "backend '" + b + "': fastdds or cyclone", -1;
    p.backend = *backend;
  } else if (a == "--team-hosts") {
    auto hosts = transport::parse_address_list(argv[++i]);
    if (!hosts) return error = "--team-hosts: " + hosts.status().message(), -1;
    auto network = transport::unicast_peers_scope(*hosts);
    if (!network) return error = "--team-hosts: " + network.status().message(), -1;
    p.network = *network;
  } else {
    return 0;
  }
  return 1;
}

// --for S: seconds in (0, 3600].
int parse_for(const char* value, std::chrono::milliseconds& out) {
  const double seconds = std::atof(value);
  if (!(seconds > 0 && seconds <= 3600)) return -1;
  out = std::chrono::milliseconds(static_cast<long>(seconds * 1000));
  return 1;
}

std::atomic<bool> g_interrupted{false};
void on_interrupt(int) { g_interrupted = true; }

int echo_command(int argc, char** argv) {
  services::EchoOptions o;
  std::string error;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (const int r = observer_option(argc, argv, i, o.run_id, o.participant, error); r != 0) {
      if (r < 0) return fail_usage("cobsp echo: " + error);
    } else if (a == "--robot" && i + 1 < argc) {
      const long r2 = std::atol(argv[++i]);
      if (r2 < 1) return fail_usage("cobsp echo: --robot must be >= 1");
      o.robot = static_cast<std::uint32_t>(r2);
    } else if (a == "--count" && i + 1 < argc) {
      o.count = std::atol(argv[++i]);
      if (o.count < 1) return fail_usage("cobsp echo: --count must be >= 1");
    } else if (a == "--for" && i + 1 < argc) {
      if (parse_for(argv[++i], o.watch) < 0) return fail_usage("cobsp echo: --for must be in (0, 3600] s");
    } else if (o.topic.empty() && a.rfind("--", 0) != 0) {
      o.topic = a;
    } else {
      return fail_usage("cobsp echo: unknown or incomplete argument '" + a + "'");
    }
  }
  if (o.topic.empty() || o.run_id.empty()) {
    return fail_usage("cobsp echo: give TOPIC (sensors, measurements, belief, decisions, repair, truth) and --run-id ID");
  }
  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
  auto echoed = services::echo_topic(
      o, [](const nlohmann::json& j) { std::printf("%s\n", j.dump().c_str()); std::fflush(stdout); },
      &g_interrupted);
  if (!echoed) {
    std::fprintf(stderr, "cobsp echo: %s\n", echoed.status().to_string().c_str());
    return echoed.status().code() == StatusCode::kInvalidArgument ? 2 : 1;
  }
  std::fprintf(stderr, "cobsp echo: %ld samples\n", *echoed);
  return 0;
}

int status_command(int argc, char** argv) {
  services::TeamStatusOptions o;
  std::string error;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (const int r = observer_option(argc, argv, i, o.run_id, o.participant, error); r != 0) {
      if (r < 0) return fail_usage("cobsp status: " + error);
    } else if (a == "--for" && i + 1 < argc) {
      if (parse_for(argv[++i], o.watch) < 0) {
        return fail_usage("cobsp status: --for must be in (0, 3600] s");
      }
    } else {
      return fail_usage("cobsp status: unknown or incomplete argument '" + a + "'");
    }
  }
  if (o.run_id.empty()) return fail_usage("cobsp status: --run-id ID is needed");
  auto status = services::observe_team(o);
  if (!status) {
    std::fprintf(stderr, "cobsp status: %s\n", status.status().to_string().c_str());
    return status.status().code() == StatusCode::kInvalidArgument ? 2 : 1;
  }
  std::printf("%s\n", status->dump(2).c_str());
  if ((*status)["robots"].empty()) {
    std::fprintf(stderr, "cobsp status: no robot of run '%s' seen on domain %u\n",
                 o.run_id.c_str(), o.participant.domain_id);
    return 1;
  }
  return 0;
}

int wire_command(int argc, char** argv) {
  tools::CaptureAnalyzer analyzer;
  double per = 0;
  std::optional<double> steady_after;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--per" && i + 1 < argc) {
      per = std::atof(argv[++i]);
      if (!(per > 0)) return fail_usage("cobsp wire: --per must be > 0");
    } else if (a == "--steady-after" && i + 1 < argc) {
      steady_after = std::atof(argv[++i]);
      if (!(*steady_after >= 0)) return fail_usage("cobsp wire: --steady-after must be >= 0");
    } else if (a.rfind("--", 0) == 0) {
      return fail_usage("cobsp wire: unknown argument '" + a + "'");
    } else {
      files.push_back(a);
    }
  }
  if (files.empty()) return fail_usage("cobsp wire: give one or more pcap files");
  std::optional<double> first;
  if (steady_after) {
    for (const std::string& f : files) {
      auto t = tools::CaptureAnalyzer::first_time(f);
      if (!t) return fail_usage("cobsp wire: " + t.status().message());
      first = first ? std::min(*first, *t) : *t;
    }
    analyzer.set_window(*first + *steady_after);
  }
  for (const std::string& f : files) {
    if (Status s = analyzer.add_file(f); !s) return fail_usage("cobsp wire: " + s.message());
  }
  const tools::WireBytes b = analyzer.bytes();
  nlohmann::json topics = nlohmann::json::object();
  for (const auto& [t, n] : b.data_by_topic) topics[t]["data"] = n;
  for (const auto& [t, n] : b.reliability_by_topic) topics[t]["reliability"] = n;
  for (const auto& [t, n] : b.samples_by_topic) topics[t]["samples"] = n;
  for (const auto& [t, n] : b.copies_by_topic) {
    topics[t]["copies"] = n;
    if (n) topics[t]["data_per_copy"] = static_cast<double>(b.data_by_topic.count(t) ? b.data_by_topic.at(t) : 0) / static_cast<double>(n);
  }
  nlohmann::json out{{"datagrams", b.datagrams},
                     {"bytes",
                      {{"discovery", b.discovery},
                       {"data", b.data},
                       {"reliability", b.reliability},
                       {"repairs", b.repairs},
                       {"unattributed", b.unattributed}}},
                     {"topics", topics}};
  if (per > 0) {
    nlohmann::json divided = nlohmann::json::object();
    for (const char* k : {"discovery", "data", "reliability", "repairs"}) {
      divided[k] = out["bytes"][k].get<double>() / per;
    }
    for (auto& [t, v] : topics.items()) {
      for (const char* k : {"data", "reliability"}) {
        if (v.contains(k)) divided["topics"][t][k] = v[k].get<double>() / per;
      }
    }
    out["per"] = per;
    out["bytes_per"] = divided;
  }
  if (steady_after) {
    const auto& w = b.window;
    const auto share = [&](std::uint64_t n) {
      return w.data ? static_cast<double>(n) / static_cast<double>(w.data) : 0.0;
    };
    out["steady"] = {{"after_s", *steady_after},
                     {"seconds", w.set ? w.last_s - w.first_s : 0.0},
                     {"datagrams", w.datagrams},
                     {"bytes",
                      {{"discovery", w.discovery},
                       {"data", w.data},
                       {"reliability", w.reliability},
                       {"repairs", w.repairs}}},
                     {"discovery_over_data", share(w.discovery)},
                     {"reliability_over_data", share(w.reliability)}};
  }
  std::printf("%s\n", out.dump(2).c_str());
  return 0;
}

int usage() {
  std::fprintf(stderr,
               "usage: cobsp run FILE --plan METHOD... [--backend fastdds|cyclone|mixed] "
               "[--domain N] [--run-id ID] [--team-hosts A,B,..] [--processes [--journal DIR] "
               "[--launch NODE=PREFIX]...] [--live [--speed X]] [cobsp sim options]\n"
               "       cobsp status --run-id ID [--domain N] [--backend fastdds|cyclone] "
               "[--team-hosts A,B,..] [--for S]\n"
               "       cobsp echo TOPIC --run-id ID [--robot N] [--count K] [--for S] "
               "[--domain N] [--backend fastdds|cyclone] [--team-hosts A,B,..]\n"
               "       cobsp wire PCAP... [--per N]\n"
               "       cobsp sim FILE [options]        (cobsp-sim)\n"
               "       cobsp reference DIR [options]   (cobsp-reference)\n");
  return 2;
}

int run_command(int argc, char** argv) {
  std::string backend = "fastdds";
  std::uint32_t domain = 0;
  bool planned = false, processes = false, live = false;
  double speed = 1.0;
  std::string journal, run_id;
  std::vector<std::string> team_hosts;
  std::map<std::uint32_t, std::vector<std::string>> launch;
  std::vector<char*> rest{const_cast<char*>("cobsp run")};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--backend" && i + 1 < argc) {
      backend = argv[++i];
    } else if (a == "--domain" && i + 1 < argc) {
      const int d = std::atoi(argv[++i]);
      if (d < 0 || d > 232) return usage();
      domain = static_cast<std::uint32_t>(d);
    } else if (a == "--processes") {
      processes = true;
    } else if (a == "--journal" && i + 1 < argc) {
      journal = argv[++i];
    } else if (a == "--run-id" && i + 1 < argc) {
      run_id = argv[++i];
    } else if (a == "--team-hosts" && i + 1 < argc) {
      auto hosts = transport::parse_address_list(argv[++i]);
      if (!hosts) {
        std::fprintf(stderr, "cobsp run: --team-hosts: %s\n", hosts.status().message().c_str());
        return 2;
      }
      team_hosts = std::move(*hosts);
    } else if (a == "--launch" && i + 1 < argc) {
      auto node = launch_prefix(argv[++i]);
      if (!node) {
        std::fprintf(stderr, "cobsp run: --launch: %s\n", node.status().message().c_str());
        return 2;
      }
      launch[node->first] = std::move(node->second);
    } else if (a == "--live") {
      live = true;
    } else if (a == "--speed" && i + 1 < argc) {
      speed = std::strtod(argv[++i], nullptr);
    } else {
      planned |= a == "--plan";
      rest.push_back(argv[i]);
    }
  }
  if (!planned) {
    std::fprintf(stderr, "cobsp run: a team over DDS is a closed loop: give --plan METHOD\n");
    return 2;
  }
  auto dds = services::dds_team_backends(backend);
  if (!dds) {
    std::fprintf(stderr, "cobsp run: %s\n", dds.status().message().c_str());
    return 2;
  }
  dds->domain_id = domain;
  dds->team_hosts = team_hosts;
  dds->live.speed = speed;
  if (!launch.empty() && !processes) {
    std::fprintf(stderr, "cobsp run: --launch needs --processes\n");
    return 2;
  }
  dds->launch = launch;
  if (processes) {
    // cobsp-estimator and cobsp-planner are installed next to cobsp.
    std::error_code ec;
    const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (ec) {
      std::fprintf(stderr, "cobsp run: cannot find my own directory: %s\n", ec.message().c_str());
      return 1;
    }
    dds->processes = true;
    dds->service_dir = self.parent_path().string();
    dds->journal_dir = journal;
  } else if (!journal.empty()) {
    std::fprintf(stderr, "cobsp run: --journal needs --processes\n");
    return 2;
  }
  if (Status s = dds->validate(); !s) {
    std::fprintf(stderr, "cobsp run: %s\n", s.message().c_str());
    return 2;
  }
  if (!run_id.empty()) {
    if (auto t = services::team_topics(run_id); !t) {
      std::fprintf(stderr, "cobsp run: --run-id: %s\n", t.status().message().c_str());
      return 2;
    }
  }
  const services::DdsTeamOptions options = *dds;
  auto runs = std::make_shared<int>(0);
  const tools::ClosedLoopRunner runner =
      [options, run_id, runs, live](const sim::Scenario& scenario, const sim::World& world,
                              std::uint64_t seed, const sim::ClosedLoopOptions& loop,
                              const sim::Progress& progress) -> Result<tools::ClosedLoopRun> {
    // Run k: ID, then ID_1, ID_2, ... (without --run-id: one of this process).
    services::DdsTeamOptions o = options;
    sim::ClosedLoopOptions loop_options = loop;
    loop_options.live = live;
    const int k = (*runs)++;
    o.run_id = run_id.empty() ? "run" + std::to_string(::getpid()) + "_" + std::to_string(k)
                              : (k == 0 ? run_id : run_id + "_" + std::to_string(k));
    std::fprintf(stderr, "cobsp run: run id %s (cobsp status --run-id %s --domain %u)\n",
                 o.run_id.c_str(), o.run_id.c_str(), o.domain_id);
    auto team = services::run_team_over_dds(scenario, world, seed, loop_options, o, progress);
    if (!team) return team.status();
    std::fprintf(stderr, "\ncobsp run: transport counters of seed %llu: %s\n",
                 static_cast<unsigned long long>(seed),
                 services::counters_json(team->counters, team->run).dump().c_str());
    tools::ClosedLoopRun out{std::move(team->run), nlohmann::json::array()};
    for (nlohmann::json& p : team->plans) out.plans.push_back(std::move(p));
    return out;
  };
  rest.push_back(nullptr);
  return tools::sim_command(static_cast<int>(rest.size()) - 1, rest.data(), "cobsp run", runner);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage();
  const std::string command = argv[1];
  if (command == "run") return run_command(argc - 1, argv + 1);
  if (command == "sim") {
    return tools::sim_command(argc - 1, argv + 1, "cobsp sim", tools::in_memory_runner());
  }
  if (command == "reference") return tools::reference_command(argc - 1, argv + 1);
  if (command == "status") return status_command(argc - 1, argv + 1);
  if (command == "echo") return echo_command(argc - 1, argv + 1);
  if (command == "wire") return wire_command(argc - 1, argv + 1);
  return usage();
}
