// A whole factor graph cut into per-keyframe updates for incremental
// smoothing, by the estimator's insertion rule: a factor joins at the newest
// keyframe it touches; a landmark enters when it is constrained (at its
// first observation if it has a prior, else at the second keyframe that
// observes it: several robots at one keyframe may have no baseline). Used to replay
// reference graphs and recorded runs through the incremental smoother.
#pragma once

#include <vector>

#include "graph/factor_graph.hpp"

namespace cobsp::graph {

struct KeyframeUpdate {
  std::vector<FactorPtr> factors;
  Values values;  // the variables these factors bring in, from `initial`
};

// updates[k] holds keyframe k's factors (of all robots).
std::vector<KeyframeUpdate> keyframe_updates(const FactorGraph& graph, const Values& initial);

}  // namespace cobsp::graph
