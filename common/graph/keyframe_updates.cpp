#include "graph/keyframe_updates.hpp"

#include <algorithm>
#include <map>
#include <set>

namespace cobsp::graph {

std::vector<KeyframeUpdate> keyframe_updates(const FactorGraph& graph, const Values& initial) {
  std::map<Key, std::vector<int>> seen_by;  // landmark -> observing keyframes
  std::set<Key> with_prior;
  int last = 0;
  for (const FactorPtr& f : graph.factors()) {
    int kf = -1;
    for (Key k : f->keys()) {
      if (k.kind() != VariableKind::kLandmark) kf = std::max(kf, static_cast<int>(k.index()));
    }
    last = std::max(last, kf);
    for (Key k : f->keys()) {
      if (k.kind() != VariableKind::kLandmark) continue;
      if (kf < 0) with_prior.insert(k);
      if (kf >= 0) seen_by[k].push_back(kf);
    }
  }
  std::map<Key, int> enters;
  for (auto& [l, seen] : seen_by) {
    std::sort(seen.begin(), seen.end());
    seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
    enters[l] = with_prior.count(l) || seen.size() < 2 ? seen.front() : seen[1];
  }
  std::vector<std::pair<int, FactorPtr>> grouped;
  for (const FactorPtr& f : graph.factors()) {
    int group = 0;
    for (Key k : f->keys()) {
      const auto it = enters.find(k);
      group = std::max(group, k.kind() == VariableKind::kLandmark
                                  ? (it != enters.end() ? it->second : 0)
                                  : static_cast<int>(k.index()));
    }
    grouped.emplace_back(group, f);
  }
  std::stable_sort(grouped.begin(), grouped.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<KeyframeUpdate> updates(static_cast<std::size_t>(last + 1));
  std::set<Key> placed;
  for (const auto& [group, f] : grouped) {
    KeyframeUpdate& u = updates[static_cast<std::size_t>(group)];
    u.factors.push_back(f);
    for (Key k : f->keys()) {
      if (placed.insert(k).second) u.values.insert_or_assign(k, initial.at(k));
    }
  }
  return updates;
}

}  // namespace cobsp::graph
