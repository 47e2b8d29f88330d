#include "cobsp_sim/world.hpp"

#include <cmath>

#include "cobsp_sim/random.hpp"

namespace cobsp::sim {

const char* to_string(RegionKind kind) {
  switch (kind) {
    case RegionKind::kKnown:
      return "known";
    case RegionKind::kDark:
      return "dark";
    case RegionKind::kGoal:
      return "goal";
    case RegionKind::kObstacle:
      return "obstacle";
  }
  return "unknown";
}

Status WorldSpec::validate() const {
  if (!area.valid())
    return invalid_argument("world.area must have x_max > x_min and y_max > y_min");
  if (!(landmark_density >= 0.0 && landmark_density <= 1.0)) {
    return invalid_argument("world.landmark_density_per_m2 must be in [0, 1]");
  }
  if (!(landmark_init_sigma >= 0.0)) {
    return invalid_argument("world.landmark_init_sigma_m must be >= 0");
  }
  for (std::size_t i = 0; i < regions.size(); ++i) {
    const Region& r = regions[i];
    const std::string where = "world.regions[" + std::to_string(i) + "] (" + r.name + ")";
    if (r.name.empty()) return invalid_argument(where + ": name must not be empty");
    if (!r.area.valid()) return invalid_argument(where + ": area must have max > min");
    if (r.kind == RegionKind::kKnown && !(r.prior_sigma > 0.0 && std::isfinite(r.prior_sigma))) {
      return invalid_argument(where + ": a known region needs prior_sigma_m > 0");
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (regions[j].name == r.name) return invalid_argument(where + ": duplicate region name");
    }
  }
  return Status::ok();
}

const Region* WorldSpec::region(const std::string& name) const {
  for (const Region& r : regions) {
    if (r.name == name) return &r;
  }
  return nullptr;
}

Result<World> generate_world(const WorldSpec& spec, std::uint64_t seed) {
  if (Status s = spec.validate(); !s) return s;
  World w;
  w.spec = spec;
  Rng rng(seed, Stream::kWorld);
  const auto count =
      static_cast<std::uint64_t>(std::llround(spec.landmark_density * spec.area.area()));
  std::uint64_t id = 0;
  for (std::uint64_t n = 0; n < count; ++n) {
    const double x = rng.uniform(spec.area.x_min, spec.area.x_max);
    const double y = rng.uniform(spec.area.y_min, spec.area.y_max);
    bool dark = false;
    int known = -1;
    for (std::size_t i = 0; i < spec.regions.size(); ++i) {
      const Region& r = spec.regions[i];
      if (!r.area.contains(x, y)) continue;
      if (r.kind == RegionKind::kDark) dark = true;
      if (r.kind == RegionKind::kKnown && known < 0) known = static_cast<int>(i);
    }
    ++id;  // ids stay stable whether or not a landmark is dropped
    if (dark) continue;
    w.landmarks.push_back({id, Eigen::Vector3d(x, y, 0.0), known});
  }
  return w;
}

std::map<std::uint64_t, estimation::KnownOrInitialLandmark> World::estimator_map(
    std::uint64_t seed) const {
  Rng rng(seed, Stream::kLandmarkInit);
  std::map<std::uint64_t, estimation::KnownOrInitialLandmark> out;
  for (const Landmark& l : landmarks) {
    estimation::KnownOrInitialLandmark m;
    const Eigen::Vector3d noise(rng.normal(), rng.normal(), rng.normal());
    if (l.known_region >= 0) {
      m.known = true;
      m.prior_sigma = spec.regions[static_cast<std::size_t>(l.known_region)].prior_sigma;
      // The prior's mean is off by its own sigma, as a real survey would be.
      m.p_W = l.p_W + m.prior_sigma * noise;
    } else {
      m.p_W = l.p_W + spec.landmark_init_sigma * noise;
    }
    out.emplace(l.id, m);
  }
  return out;
}

}  // namespace cobsp::sim
