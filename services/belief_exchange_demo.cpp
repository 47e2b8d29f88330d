// cobsp-belief-exchange: the smallest real thing the system does today.
// Two participants in one process, one per DDS vendor, each the estimator
// of one robot, publish their robot's Belief every keyframe on the team's
// belief topic and print what they receive from the other. Writes a JSON
// summary to --out (default results/). Exit code 0 when every belief
// arrived, equal to what was sent.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "transport/participant.hpp"
#include "transport/topics.hpp"

namespace cobsp {
namespace {

using transport::Backend;

struct Options {
  int keyframes = 5;
  int period_ms = 200;
  std::uint32_t domain_id = 0;
  std::string out = "results";
};

// A robot flying straight at 15 m/s and 100 m altitude whose position
// uncertainty grows with time (dead reckoning): plausible, not estimated.
msg::Belief belief_at(std::uint32_t robot, int keyframe) {
  msg::Belief b;
  b.robot_id = robot;
  b.seq = static_cast<std::uint64_t>(keyframe) + 1;
  b.keyframe = static_cast<std::uint32_t>(keyframe);
  b.stamp = keyframe;
  const double y = 50.0 * robot;
  b.p_WB = {15.0 * keyframe, y, 100.0};
  b.v_WB = {15.0, 0.0, 0.0};
  b.covariance = msg::Matrix15::Identity() * 1e-4;
  b.covariance.block<3, 3>(0, 0) *= 1e4 * (1.0 + 0.5 * keyframe);  // m^2
  return b;
}

struct Robot {
  Backend backend;
  std::uint32_t robot_id;
  std::unique_ptr<transport::Participant> participant;
  std::optional<transport::Publisher<msg::Belief>> publisher;
  std::optional<transport::Subscriber<msg::Belief>> subscriber;
  std::mutex mutex;
  std::vector<msg::Belief> received;  // from the other robot
};

int run(const Options& o) {
  Robot robots[2];
  robots[0].backend = Backend::kFastDds;
  robots[0].robot_id = 1;
  robots[1].backend = Backend::kCycloneDds;
  robots[1].robot_id = 2;
  const std::string topic(transport::Topic<msg::Belief>::kName);
  for (Robot& r : robots) {
    transport::ParticipantOptions po;
    po.backend = r.backend;
    po.domain_id = o.domain_id;
    po.name = "cobsp-estimator-" + std::to_string(r.robot_id);
    auto p = transport::Participant::create(po);
    if (!p) {
      std::fprintf(stderr, "error: %s\n", p.status().to_string().c_str());
      return 1;
    }
    r.participant = std::move(p).value();
    auto sub = r.participant->create_subscriber<msg::Belief>(
        topic, transport::Topic<msg::Belief>::kProfile, [&r](const msg::Belief& b) {
          if (b.robot_id == r.robot_id) return;  // our own, looped back
          std::printf(
              "[%-10s robot %u] received Belief robot %u seq %llu keyframe %u"
              " t=%.1f s p_WB=(%.1f, %.1f, %.1f) m sigma_p=%.2f m\n",
              std::string(to_string(r.backend)).c_str(), r.robot_id, b.robot_id,
              static_cast<unsigned long long>(b.seq), b.keyframe, b.stamp, b.p_WB.x(), b.p_WB.y(),
              b.p_WB.z(), std::sqrt(b.covariance.block<3, 3>(0, 0).trace()));
          std::lock_guard lock(r.mutex);
          r.received.push_back(b);
        });
    auto pub = r.participant->create_publisher<msg::Belief>(
        topic, transport::Topic<msg::Belief>::kProfile);
    if (!sub || !pub) {
      std::fprintf(stderr, "error: %s\n", (!sub ? sub.status() : pub.status()).to_string().c_str());
      return 1;
    }
    r.subscriber.emplace(std::move(sub).value());
    r.publisher.emplace(std::move(pub).value());
  }
  std::printf("cobsp: waiting for discovery (fastdds <-> cyclonedds on %s)\n", "localhost");
  // Both directions of every match (own endpoint + peer's): a writer can
  // see the peer's reader before that reader has matched the writer, and a
  // belief written then is lost to it (keep-last 1 leaves only the newest
  // for a late match).
  for (Robot& r : robots) {
    if (!r.publisher->wait_for_subscribers(2, std::chrono::seconds(15)) ||
        !r.subscriber->wait_for_publishers(2, std::chrono::seconds(15))) {
      std::fprintf(stderr, "error: robot %u (%s) has not matched its peer both ways within 15 s\n",
                   r.robot_id, std::string(to_string(r.backend)).c_str());
      return 1;
    }
  }
  for (int k = 0; k < o.keyframes; ++k) {
    for (Robot& r : robots) {
      if (Status s = r.publisher->write(belief_at(r.robot_id, k)); !s) {
        std::fprintf(stderr, "error: %s\n", s.to_string().c_str());
        return 1;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(o.period_ms));
  }
  // Delivery is asynchronous: wait until every belief arrived (a loaded
  // machine can take longer than a fixed pause), at most 10 s.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  const auto all_arrived = [&] {
    for (Robot& r : robots) {
      std::lock_guard lock(r.mutex);
      if (static_cast<int>(r.received.size()) < o.keyframes) return false;
    }
    return true;
  };
  while (!all_arrived() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // and nothing more than that

  bool all_ok = true;
  std::filesystem::create_directories(o.out);
  const std::string path = o.out + "/belief_exchange.json";
  std::ofstream json(path);
  json << "{\n  \"keyframes\": " << o.keyframes << ",\n  \"robots\": [\n";
  for (int i = 0; i < 2; ++i) {
    Robot& r = robots[i];
    const Robot& other = robots[1 - i];
    std::lock_guard lock(r.mutex);
    bool equal = static_cast<int>(r.received.size()) == o.keyframes;
    for (std::size_t k = 0; equal && k < r.received.size(); ++k) {
      equal = r.received[k] == belief_at(other.robot_id, static_cast<int>(k));
    }
    all_ok = all_ok && equal;
    const auto stats = r.subscriber->stats();
    json << "    {\"robot_id\": " << r.robot_id << ", \"backend\": \"" << to_string(r.backend)
         << "\", \"received_from_peer\": " << r.received.size()
         << ", \"all_equal_to_sent\": " << (equal ? "true" : "false")
         << ", \"rejected_malformed\": " << stats.rejected_malformed
         << ", \"rejected_replay\": " << stats.rejected_replay << "}" << (i == 0 ? ",\n" : "\n");
    std::printf("cobsp: robot %u (%s) received %zu of %d beliefs of robot %u%s\n", r.robot_id,
                std::string(to_string(r.backend)).c_str(), r.received.size(), o.keyframes,
                other.robot_id, equal ? ", all equal to what was sent" : ", MISMATCH");
  }
  json << "  ]\n}\n";
  std::printf("cobsp: summary written to %s\n", path.c_str());
  return all_ok ? 0 : 1;
}

int usage(const std::string& why) {
  std::fprintf(stderr,
               "cobsp-belief-exchange: %s\nusage: cobsp-belief-exchange "
               "[--keyframes N] [--period-ms MS] [--domain D] [--out DIR]\n",
               why.c_str());
  return 2;
}

}  // namespace
}  // namespace cobsp

int main(int argc, char** argv) {
  cobsp::Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (i + 1 >= argc) return cobsp::usage("missing value for " + flag);
    const std::string value = argv[++i];
    try {
      if (flag == "--keyframes") {
        o.keyframes = std::stoi(value);
      } else if (flag == "--period-ms") {
        o.period_ms = std::stoi(value);
      } else if (flag == "--domain") {
        o.domain_id = static_cast<std::uint32_t>(std::stoul(value));
      } else if (flag == "--out") {
        o.out = value;
      } else {
        return cobsp::usage("unknown flag " + flag);
      }
    } catch (const std::exception&) {
      return cobsp::usage("bad value '" + value + "' for " + flag);
    }
  }
  if (o.keyframes < 1 || o.period_ms < 0) {
    return cobsp::usage("--keyframes must be >= 1 and --period-ms >= 0");
  }
  return cobsp::run(o);
}
