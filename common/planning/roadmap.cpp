#include "planning/roadmap.hpp"

#include <ompl/base/SpaceInformation.h>
#include <ompl/base/samplers/DeterministicStateSampler.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/planners/prm/PRM.h>
#include <ompl/util/Console.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <queue>
#include <string>

namespace cobsp::planning {

namespace ob = ompl::base;
namespace og = ompl::geometric;

Status RoadmapOptions::validate() const {
  if (bounds.isEmpty() || !bounds.min().allFinite() || !bounds.max().allFinite() ||
      !(bounds.sizes().array() > 0).all()) {
    return invalid_argument("RoadmapOptions.bounds must be a finite, non-empty box");
  }
  for (std::size_t i = 0; i < obstacles.size(); ++i) {
    if (obstacles[i].isEmpty() || !obstacles[i].min().allFinite() ||
        !obstacles[i].max().allFinite()) {
      return invalid_argument("RoadmapOptions.obstacles[" + std::to_string(i) +
                              "] must be a finite, non-empty box");
    }
  }
  if (milestones < 2 || milestones > 1000000) {
    return invalid_argument("RoadmapOptions.milestones must be in [2, 1e6]");
  }
  if (!(check_resolution > 0 && std::isfinite(check_resolution))) {
    return invalid_argument("RoadmapOptions.check_resolution must be > 0 m");
  }
  if (connect_nearest < 1) return invalid_argument("RoadmapOptions.connect_nearest must be >= 1");
  return Status::ok();
}

bool Roadmap::valid(const Eigen::Vector2d& p) const {
  if (!p.allFinite() || !options_.bounds.contains(p)) return false;
  return std::none_of(options_.obstacles.begin(), options_.obstacles.end(),
                      [&](const Eigen::AlignedBox2d& o) { return o.contains(p); });
}

bool Roadmap::valid_segment(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const {
  const int steps =
      std::max(1, static_cast<int>(std::ceil((b - a).norm() / options_.check_resolution)));
  for (int i = 0; i <= steps; ++i) {
    if (!valid(a + (b - a) * (static_cast<double>(i) / steps))) return false;
  }
  return true;
}

std::size_t Roadmap::edge_count() const {
  std::size_t n = 0;
  for (const auto& a : adjacency_) n += a.size();
  return n / 2;
}

Result<Roadmap> Roadmap::build(const RoadmapOptions& options) {
  if (Status s = options.validate(); !s) return s;
  Roadmap map;
  map.options_ = options;
  ompl::msg::setLogLevel(ompl::msg::LOG_WARN);  // PRM logs its setup at info level
  auto space = std::make_shared<ob::RealVectorStateSpace>(2);
  ob::RealVectorBounds bounds(2);
  for (unsigned i = 0; i < 2; ++i) {
    bounds.setLow(i, options.bounds.min()(i));
    bounds.setHigh(i, options.bounds.max()(i));
  }
  space->setBounds(bounds);
  space->setStateSamplerAllocator([](const ob::StateSpace* s) -> ob::StateSamplerPtr {
    return std::make_shared<ob::RealVectorDeterministicStateSampler>(s);
  });
  auto si = std::make_shared<ob::SpaceInformation>(space);
  const Roadmap* self = &map;
  si->setStateValidityChecker([self](const ob::State* s) {
    const auto* v = s->as<ob::RealVectorStateSpace::StateType>();
    return self->valid(Eigen::Vector2d(v->values[0], v->values[1]));
  });
  si->setStateValidityCheckingResolution(options.check_resolution / space->getMaximumExtent());
  si->setup();
  og::PRM prm(si);
  prm.setProblemDefinition(std::make_shared<ob::ProblemDefinition>(si));
  prm.setup();
  const auto wanted = static_cast<unsigned long>(options.milestones);
  prm.growRoadmap(ob::PlannerTerminationCondition([&] { return prm.milestoneCount() >= wanted; }));

  const og::PRM::Graph& g = prm.getRoadmap();
  const auto state = boost::get(og::PRM::vertex_state_t(), g);
  const auto n = boost::num_vertices(g);
  map.milestones_.resize(n);
  map.adjacency_.assign(n, {});
  for (std::size_t v = 0; v < n; ++v) {
    const auto* s = state[v]->as<ob::RealVectorStateSpace::StateType>();
    map.milestones_[v] = Eigen::Vector2d(s->values[0], s->values[1]);
  }
  for (auto [e, end] = boost::edges(g); e != end; ++e) {
    const auto a = static_cast<int>(boost::source(*e, g));
    const auto b = static_cast<int>(boost::target(*e, g));
    const double len = (map.milestones_[static_cast<std::size_t>(a)] -
                        map.milestones_[static_cast<std::size_t>(b)])
                           .norm();
    map.adjacency_[static_cast<std::size_t>(a)].emplace_back(b, len);
    map.adjacency_[static_cast<std::size_t>(b)].emplace_back(a, len);
  }
  if (map.milestones_.size() < 2) {
    return invalid_argument("roadmap: PRM found fewer than 2 valid milestones");
  }
  return map;
}

Result<std::vector<Eigen::Vector2d>> Roadmap::leg(const Eigen::Vector2d& a,
                                                  const Eigen::Vector2d& b) const {
  if (valid_segment(a, b)) return std::vector<Eigen::Vector2d>{a, b};
  // The query points as two extra nodes, joined to their nearest visible
  // milestones.
  const int n = static_cast<int>(milestones_.size());
  const int ia = n, ib = n + 1;
  std::vector<std::vector<std::pair<int, double>>> extra(2);
  for (int q = 0; q < 2; ++q) {
    const Eigen::Vector2d& p = q == 0 ? a : b;
    std::vector<std::pair<double, int>> near;
    for (int m = 0; m < n; ++m) {
      near.emplace_back((milestones_[static_cast<std::size_t>(m)] - p).norm(), m);
    }
    std::sort(near.begin(), near.end());
    int joined = 0;
    for (const auto& [d, m] : near) {
      if (joined >= options_.connect_nearest) break;
      if (valid_segment(p, milestones_[static_cast<std::size_t>(m)])) {
        extra[static_cast<std::size_t>(q)].emplace_back(m, d);
        ++joined;
      }
    }
  }
  std::vector<double> dist(static_cast<std::size_t>(n + 2),
                           std::numeric_limits<double>::infinity());
  std::vector<int> prev(static_cast<std::size_t>(n + 2), -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  dist[static_cast<std::size_t>(ia)] = 0;
  open.emplace(0.0, ia);
  auto relax = [&](int u, int v, double w) {
    if (dist[static_cast<std::size_t>(u)] + w < dist[static_cast<std::size_t>(v)]) {
      dist[static_cast<std::size_t>(v)] = dist[static_cast<std::size_t>(u)] + w;
      prev[static_cast<std::size_t>(v)] = u;
      open.emplace(dist[static_cast<std::size_t>(v)], v);
    }
  };
  while (!open.empty()) {
    const auto [d, u] = open.top();
    open.pop();
    if (d > dist[static_cast<std::size_t>(u)]) continue;
    if (u == ib) break;
    if (u == ia) {
      for (const auto& [m, w] : extra[0]) relax(u, m, w);
      continue;
    }
    for (const auto& [m, w] : adjacency_[static_cast<std::size_t>(u)]) relax(u, m, w);
    for (const auto& [m, w] : extra[1]) {
      if (m == u) relax(u, ib, w);
    }
  }
  if (prev[static_cast<std::size_t>(ib)] < 0) {
    return invalid_argument("roadmap: no path from (" + std::to_string(a.x()) + ", " +
                            std::to_string(a.y()) + ") to (" + std::to_string(b.x()) + ", " +
                            std::to_string(b.y()) + ") on the roadmap");
  }
  std::vector<Eigen::Vector2d> nodes;
  for (int v = ib; v >= 0; v = prev[static_cast<std::size_t>(v)]) {
    nodes.push_back(v == ia ? a : v == ib ? b : milestones_[static_cast<std::size_t>(v)]);
    if (v == ia) break;
  }
  std::reverse(nodes.begin(), nodes.end());
  // Shortcuts: from each kept node, jump to the furthest visible one.
  std::vector<Eigen::Vector2d> out{nodes.front()};
  std::size_t i = 0;
  while (i + 1 < nodes.size()) {
    std::size_t j = nodes.size() - 1;
    while (j > i + 1 && !valid_segment(nodes[i], nodes[j])) --j;
    out.push_back(nodes[j]);
    i = j;
  }
  return out;
}

Result<std::vector<Eigen::Vector2d>> Roadmap::path(
    const std::vector<Eigen::Vector2d>& points) const {
  if (points.size() < 2) return invalid_argument("roadmap path: needs at least two points");
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!valid(points[i])) {
      return invalid_argument("roadmap path: point " + std::to_string(i) +
                              " is outside the bounds or in an obstacle");
    }
  }
  std::vector<Eigen::Vector2d> out{points.front()};
  for (std::size_t i = 0; i + 1 < points.size(); ++i) {
    auto l = leg(points[i], points[i + 1]);
    if (!l) return l.status().with_context("leg " + std::to_string(i));
    out.insert(out.end(), l->begin() + 1, l->end());
  }
  return out;
}

}  // namespace cobsp::planning
