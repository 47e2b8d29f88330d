// One side of a cross-process (or cross-namespace) transport test.
//
//   cobsp_transport_peer --role writer|reader --mode exchange|durable
//   cobsp_transport_peer --mode swarm --expect N --since NS --report FILE
//       --backend fastdds|cyclonedds [--domain N] [--prefix P]
//       [--interface A --peer B ...]     (unicast-peer scope; default: localhost)
//
// exchange: the writer waits for a reader on every message type's topic and
// writes empty, typical and maximal samples (and a 200 KB KnownRegion); the
// reader checks each against the same deterministic samples.
// durable: the writer publishes history first and prints READY; a reader
// started afterwards must receive exactly what the durability QoS promises.
// The writer lingers until SIGTERM; the reader exits 0 on success.
#include <csignal>
#include <cstdio>
#include <cstring>
#include <map>
#include <set>
#include <string>
#include <thread>

#include "sample_messages.hpp"
#include "transport/participant.hpp"
#include "transport/topics.hpp"

namespace cobsp::transport {
namespace {

using testing::SampleSize;
using Clock = std::chrono::steady_clock;

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

constexpr std::uint32_t kLargeRegionKey = 4;
constexpr std::size_t kLargeRegionBytes = 200 * 1024;
constexpr auto kTimeout = std::chrono::seconds(40);

struct Args {
  std::string role, mode, prefix = "cobsp_xproc";
  ParticipantOptions options;
  int expect = 0;           // swarm: peers in all, this one included
  long long since_ns = 0;   // swarm: the starter's instant (CLOCK_REALTIME)
  std::string report;       // swarm: where to write the time to match
};

int usage(const char* why) {
  std::fprintf(stderr, "cobsp_transport_peer: %s\n", why);
  return 2;
}

template <Message T>
std::string topic_name(const Args& a) {
  return a.prefix + "/" + std::string(message_name(kMessageIndex<T>));
}

template <Message T>
std::vector<T> expected_exchange() {
  std::vector<T> v = {testing::make_sample<T>(1, 1, SampleSize::kEmpty),
                      testing::make_sample<T>(2, 1, SampleSize::kTypical),
                      testing::make_sample<T>(3, 1, SampleSize::kMaximal)};
  if constexpr (std::is_same_v<T, msg::KnownRegion>) {
    v.push_back(testing::make_known_region_of_bytes(kLargeRegionKey, kLargeRegionBytes));
  }
  return v;
}

std::uint32_t sample_key(const auto& m) { return key_of(AnyMessage(m)); }

template <Message T>
bool write_exchange(Participant& p, const Args& a) {
  auto pub = p.create_publisher<T>(topic_name<T>(a), Topic<T>::kProfile);
  if (!pub) {
    std::fprintf(stderr, "%s\n", pub.status().to_string().c_str());
    return false;
  }
  if (!pub->wait_for_subscribers(1, kTimeout)) {
    std::fprintf(stderr, "no reader matched on %s\n", topic_name<T>(a).c_str());
    return false;
  }
  for (const T& m : expected_exchange<T>()) {
    if (Status s = pub->write(m); !s) {
      std::fprintf(stderr, "%s\n", s.to_string().c_str());
      return false;
    }
  }
  // Keep the publisher (and its history) alive until the test ends.
  static std::vector<std::shared_ptr<void>> keep;
  keep.push_back(std::make_shared<Publisher<T>>(std::move(pub).value()));
  return true;
}

template <Message T>
bool read_exchange(Participant& p, const Args& a) {
  auto sub = p.create_subscriber<T>(topic_name<T>(a), Topic<T>::kProfile);
  if (!sub) {
    std::fprintf(stderr, "%s\n", sub.status().to_string().c_str());
    return false;
  }
  const std::vector<T> expected = expected_exchange<T>();
  std::map<std::uint32_t, T> got;
  const auto deadline = Clock::now() + kTimeout;
  while (got.size() < expected.size() && Clock::now() < deadline) {
    sub->wait_for_samples(1, std::chrono::milliseconds(200));
    for (T& m : sub->take()) {
      const std::uint32_t key = sample_key(m);
      got.insert_or_assign(key, std::move(m));
    }
  }
  bool ok = got.size() == expected.size();
  for (const T& e : expected) {
    auto it = got.find(sample_key(e));
    if (it == got.end()) {
      std::fprintf(stderr, "%s: key %u not received\n",
                   std::string(message_name(kMessageIndex<T>)).c_str(), sample_key(e));
      ok = false;
    } else if (!(it->second == e)) {
      std::fprintf(stderr, "%s: key %u differs from what was sent\n",
                   std::string(message_name(kMessageIndex<T>)).c_str(), sample_key(e));
      ok = false;
    }
  }
  std::printf("%s %s: %zu of %zu samples equal\n", ok ? "OK" : "FAIL",
              std::string(message_name(kMessageIndex<T>)).c_str(), got.size(), expected.size());
  return ok;
}

// Durable history: 5 measurement batches of robot 1 (deep history), and two
// beliefs for each of robots 1..3 (keep-last 1: only seq 2 survives).
constexpr std::uint64_t kDurableBatches = 5;
constexpr std::uint32_t kDurableRobots = 3;

int run_durable_writer(Participant& p, const Args& a) {
  auto batches = p.create_publisher<msg::MeasurementBatch>(topic_name<msg::MeasurementBatch>(a),
                                                           QosProfile::kMeasurementLog);
  auto beliefs =
      p.create_publisher<msg::Belief>(topic_name<msg::Belief>(a), QosProfile::kBeliefState);
  if (!batches || !beliefs) return usage("cannot create publishers");
  for (std::uint64_t s = 1; s <= kDurableBatches; ++s) {
    if (!batches->write(testing::make_batch(1, s, SampleSize::kTypical))) return 1;
  }
  for (std::uint32_t r = 1; r <= kDurableRobots; ++r) {
    for (std::uint64_t s = 1; s <= 2; ++s) {
      if (!beliefs->write(testing::make_belief(r, s, SampleSize::kTypical))) return 1;
    }
  }
  std::printf("READY\n");
  std::fflush(stdout);
  const auto deadline = Clock::now() + std::chrono::seconds(120);
  while (!g_stop && Clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return 0;
}

int run_durable_reader(Participant& p, const Args& a) {
  auto batches = p.create_subscriber<msg::MeasurementBatch>(topic_name<msg::MeasurementBatch>(a),
                                                            QosProfile::kMeasurementLog);
  auto beliefs =
      p.create_subscriber<msg::Belief>(topic_name<msg::Belief>(a), QosProfile::kBeliefState);
  if (!batches || !beliefs) return usage("cannot create subscribers");
  std::vector<msg::MeasurementBatch> got_batches;
  std::vector<msg::Belief> got_beliefs;
  const auto collect = [&] {
    for (auto& b : batches->take()) got_batches.push_back(std::move(b));
    for (auto& b : beliefs->take()) got_beliefs.push_back(std::move(b));
  };
  const auto deadline = Clock::now() + kTimeout;
  while ((got_batches.size() < kDurableBatches || got_beliefs.size() < kDurableRobots) &&
         Clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    collect();
  }
  // Anything beyond the promise would arrive now.
  std::this_thread::sleep_for(std::chrono::seconds(1));
  collect();
  bool ok = got_batches.size() == kDurableBatches && got_beliefs.size() == kDurableRobots;
  for (std::size_t i = 0; ok && i < got_batches.size(); ++i) {
    ok = got_batches[i] == testing::make_batch(1, i + 1, SampleSize::kTypical);
  }
  std::set<std::uint32_t> robots;
  for (const msg::Belief& b : got_beliefs) {
    ok = ok && b == testing::make_belief(b.robot_id, 2, SampleSize::kTypical);
    robots.insert(b.robot_id);
  }
  ok = ok && robots.size() == kDurableRobots;
  std::printf(
      "%s durable: %zu of %llu batches in order, %zu beliefs (want %u, "
      "each the last of its robot)\n",
      ok ? "OK" : "FAIL", got_batches.size(), static_cast<unsigned long long>(kDurableBatches),
      got_beliefs.size(), kDurableRobots);
  return ok ? 0 : 1;
}

// swarm: one of N peers started at the same instant, each with a writer
// and a reader on one topic; once its endpoints matched all N-1 others'
// both ways, it writes the milliseconds since `--since` (a CLOCK_REALTIME
// epoch in ns, the starter's instant) to the report file, then lingers
// until SIGTERM (so the others can match it).
int run_swarm(Participant& p, const Args& a) {
  const std::string topic = a.prefix + "/swarm";
  auto pub = p.create_publisher<msg::Belief>(topic, QosProfile::kBeliefState);
  auto sub = p.create_subscriber<msg::Belief>(topic, QosProfile::kBeliefState);
  if (!pub || !sub) return usage("cannot create the swarm's endpoints");
  const int others = a.expect - 1;
  const auto deadline = Clock::now() + std::chrono::seconds(60);
  while (!g_stop && Clock::now() < deadline &&
         (pub->matched_subscribers() < others + 1 || sub->matched_publishers() < others + 1)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  // Its own reader and writer match each other too: others + 1.
  if (pub->matched_subscribers() < others + 1 || sub->matched_publishers() < others + 1) return 1;
  const auto now = std::chrono::system_clock::now().time_since_epoch();
  const double ms =
      static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(now).count() -
                          a.since_ns) / 1e6;
  if (std::FILE* f = std::fopen(a.report.c_str(), "w")) {
    std::fprintf(f, "%.3f\n", ms);
    std::fclose(f);
  }
  while (!g_stop && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  return 0;
}

int run(int argc, char** argv) {
  Args a;
  a.options.name = "cobsp-transport-peer";
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (i + 1 >= argc) return usage(("missing value for " + flag).c_str());
    const std::string value = argv[++i];
    if (flag == "--role") {
      a.role = value;
    } else if (flag == "--mode") {
      a.mode = value;
    } else if (flag == "--prefix") {
      a.prefix = value;
    } else if (flag == "--domain") {
      a.options.domain_id = static_cast<std::uint32_t>(std::stoul(value));
    } else if (flag == "--backend") {
      auto b = parse_backend(value);
      if (!b) return usage(b.status().message().c_str());
      a.options.backend = *b;
    } else if (flag == "--interface") {
      a.options.network.scope = NetworkOptions::Scope::kUnicastPeers;
      a.options.network.interface_address = value;
    } else if (flag == "--peer") {
      a.options.network.peers.push_back(value);
    } else if (flag == "--expect") {
      a.expect = std::stoi(value);
    } else if (flag == "--since") {
      a.since_ns = std::stoll(value);
    } else if (flag == "--report") {
      a.report = value;
    } else {
      return usage(("unknown flag " + flag).c_str());
    }
  }
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  auto participant = Participant::create(a.options);
  if (!participant) return usage(participant.status().to_string().c_str());
  Participant& p = *participant.value();

  if (a.mode == "swarm") return run_swarm(p, a);
  if (a.mode == "durable") {
    if (a.role == "writer") return run_durable_writer(p, a);
    if (a.role == "reader") return run_durable_reader(p, a);
  } else if (a.mode == "exchange") {
    bool ok = true;
    if (a.role == "writer") {
      [&]<std::size_t... I>(std::index_sequence<I...>) {
        ((ok = ok && write_exchange<std::variant_alternative_t<I, AnyMessage>>(p, a)), ...);
      }
      (std::make_index_sequence<kMessageTypeCount>());
      if (!ok) return 1;
      std::printf("WRITTEN\n");
      std::fflush(stdout);
      const auto deadline = Clock::now() + std::chrono::seconds(120);
      while (!g_stop && Clock::now() < deadline) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
      return 0;
    }
    if (a.role == "reader") {
      // Subscribe to every type at once so the writer's matching waits
      // overlap; then check them.
      [&]<std::size_t... I>(std::index_sequence<I...>) {
        std::vector<std::thread> readers;
        std::vector<int> results(sizeof...(I), 0);
        (readers.emplace_back([&, idx = I] {
          results[idx] = read_exchange<std::variant_alternative_t<I, AnyMessage>>(p, a);
        }),
         ...);
        for (auto& t : readers) t.join();
        for (int r : results) ok = ok && r != 0;
      }
      (std::make_index_sequence<kMessageTypeCount>());
      return ok ? 0 : 1;
    }
  }
  return usage("--role must be writer or reader, --mode exchange or durable");
}

}  // namespace
}  // namespace cobsp::transport

int main(int argc, char** argv) { return cobsp::transport::run(argc, argv); }
