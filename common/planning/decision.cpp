#include "planning/decision.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <queue>
#include <set>

#include "core/parallel.hpp"

namespace cobsp::planning {

const char* to_string(PlanStatus status) {
  switch (status) {
    case PlanStatus::kSolved:
      return "solved";
    case PlanStatus::kApproximate:
      return "approximate";
    case PlanStatus::kTimeout:
      return "timeout";
    case PlanStatus::kInvalidStart:
      return "invalid start";
  }
  return "unknown";
}

const char* to_string(PlanningMethod method) {
  switch (method) {
    case PlanningMethod::kShortestPath:
      return "Shortest-Path";
    case PlanningMethod::kBsp:
      return "BSP";
    case PlanningMethod::kBspCalib:
      return "BSP-Calib";
    case PlanningMethod::kBspMr:
      return "BSP-MR";
    case PlanningMethod::kExpendableMr:
      return "Expendable-MR";
  }
  return "unknown";
}

Result<PlanningMethod> planning_method_from_string(const std::string& name) {
  for (PlanningMethod m :
       {PlanningMethod::kShortestPath, PlanningMethod::kBsp, PlanningMethod::kBspCalib,
        PlanningMethod::kBspMr, PlanningMethod::kExpendableMr}) {
    if (name == to_string(m)) return m;
  }
  return invalid_argument("unknown planning method '" + name +
                          "' (Shortest-Path, BSP, BSP-Calib, BSP-MR, Expendable-MR)");
}

Status DecisionOptions::validate() const {
  if (Status s = objective.validate(); !s) return s;
  if (!(time_limit >= 0 && std::isfinite(time_limit))) {
    return invalid_argument("DecisionOptions.time_limit must be >= 0 s");
  }
  if (max_exhaustive < 1 || max_sweeps < 1) {
    return invalid_argument("DecisionOptions: max_exhaustive and max_sweeps must be >= 1");
  }
  if (threads < 1 || threads > kMaxThreads) {
    return invalid_argument("DecisionOptions.threads must be in [1, " +
                            std::to_string(kMaxThreads) + "], got " + std::to_string(threads));
  }
  if (max_certified < 1 || certified_batch < 1) {
    return invalid_argument("DecisionOptions: max_certified and certified_batch must be >= 1");
  }
  if (own_bounds_max_prior < 0) {
    return invalid_argument("DecisionOptions.own_bounds_max_prior must be >= 0 dimensions");
  }
  return Status::ok();
}

namespace {
// Why a search cannot start (empty: it can).
std::string refusal(const std::vector<std::size_t>& sizes, const DecisionOptions& options) {
  if (Status s = options.validate(); !s) return s.message();
  for (std::size_t n : sizes) {
    if (n == 0) return "a robot has no candidates";
  }
  return "";
}

// A search's status and message from what it found: a choice or none,
// whether it ran to the end, the first failure.
void conclude(SearchResult& out, bool complete, const std::string& failure) {
  if (out.choice.empty()) {
    out.status = PlanStatus::kTimeout;
    out.message = failure.empty() ? "time limit reached before any evaluation"
                                  : "no combination could be evaluated: " + failure;
    return;
  }
  out.status = complete ? PlanStatus::kSolved : PlanStatus::kApproximate;
  out.message = complete ? "" : "time limit reached: best of the combinations evaluated";
  if (!failure.empty()) {
    out.message += (out.message.empty() ? "" : "; ") + ("some failed: " + failure);
  }
}

// Every combination of one candidate per robot (sizes[r] for robot r), in
// exhaustive search's order: robot 0's index fastest.
std::vector<std::vector<std::size_t>> all_combinations(const std::vector<std::size_t>& sizes) {
  std::vector<std::vector<std::size_t>> all;
  std::vector<std::size_t> c(sizes.size(), 0);
  for (bool more = true; more;) {
    all.push_back(c);
    more = false;
    for (std::size_t r = 0; r < c.size(); ++r) {  // odometer
      if (++c[r] < sizes[r]) {
        more = true;
        break;
      }
      c[r] = 0;
    }
  }
  return all;
}
}  // namespace

SearchResult search_combinations(const std::vector<std::size_t>& sizes, const CombinationCost& cost,
                                 const DecisionOptions& options) {
  SearchResult out;
  out.message = refusal(sizes, options);
  if (!out.message.empty()) return out;
  long total = 1;
  for (std::size_t n : sizes) {
    total = total > options.max_exhaustive ? total : total * static_cast<long>(n);
  }
  const auto start = std::chrono::steady_clock::now();
  auto out_of_time = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >=
           options.time_limit;
  };
  out.cost = std::numeric_limits<double>::infinity();
  std::string failure;
  bool complete = true;
  // Evaluates a batch on the threads, then takes the results in the batch's
  // order (as one thread would have met them): the same choice, cost and
  // count for any thread count. A combination whose turn comes after the
  // time limit is skipped. Returns each one's cost (infinity: failed or
  // skipped).
  auto evaluate = [&](const std::vector<std::vector<std::size_t>>& batch) {
    std::vector<std::optional<Result<double>>> results(batch.size());
    parallel_for(batch.size(), options.threads, [&](std::size_t i) {
      if (!out_of_time()) results[i].emplace(cost(batch[i]));
    });
    std::vector<double> values(batch.size(), std::numeric_limits<double>::infinity());
    for (std::size_t i = 0; i < batch.size(); ++i) {
      if (!results[i]) {
        complete = false;
        continue;
      }
      ++out.evaluated;
      out.order.push_back(batch[i]);
      Result<double>& v = *results[i];
      if (!v) {
        if (failure.empty()) failure = v.status().message();
        continue;
      }
      values[i] = *v;
      if (*v < out.cost) {
        out.cost = *v;
        out.choice = batch[i];
      }
    }
    return values;
  };
  if (total <= options.max_exhaustive) {
    out.exhaustive = true;
    (void)evaluate(all_combinations(sizes));
  } else {
    out.exhaustive = false;
    std::vector<std::size_t> c(sizes.size(), 0);
    double current = evaluate({c})[0];
    bool changed = true;
    for (int sweep = 0; sweep < options.max_sweeps && changed && complete; ++sweep) {
      changed = false;
      for (std::size_t r = 0; r < c.size() && complete; ++r) {
        // Robot r's other candidates with the others held, at once.
        std::vector<std::vector<std::size_t>> batch;
        for (std::size_t i = 0; i < sizes[r]; ++i) {
          if (i == c[r]) continue;
          batch.push_back(c);
          batch.back()[r] = i;
        }
        const std::vector<double> values = evaluate(batch);
        std::size_t best = c[r];
        for (std::size_t j = 0; j < batch.size(); ++j) {
          if (values[j] < current) {
            current = values[j];
            best = batch[j][r];
          }
        }
        if (best != c[r]) {
          c[r] = best;
          changed = true;
        }
      }
    }
  }
  conclude(out, complete, failure);
  return out;
}

SearchResult certified_search(const std::vector<std::size_t>& sizes, const CombinationBound& lower,
                              const CertifiedCost& cost, const DecisionOptions& options,
                              const RefinedBound* refined) {
  SearchResult out;
  out.exhaustive = false;
  out.message = refusal(sizes, options);
  if (!out.message.empty()) return out;
  long total = 1;
  for (std::size_t n : sizes) {
    total *= static_cast<long>(n);
    if (total > options.max_certified) {
      out.message = "more than max_certified (" + std::to_string(options.max_certified) +
                    ") combinations to bound";
      return out;
    }
  }
  const auto start = std::chrono::steady_clock::now();
  auto out_of_time = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >=
           options.time_limit;
  };
  // Every combination in exhaustive search's order, its bound, and the
  // order of increasing bound (ties by that order).
  const std::vector<std::vector<std::size_t>> all = all_combinations(sizes);
  std::vector<BoundedCost> bound;
  double margin = 0;
  for (const std::vector<std::size_t>& c : all) {
    bound.push_back(lower(c));
    // A bound that is not a number bounds nothing: -inf (never pruned, first
    // in the order), not an undefined sort.
    if (std::isnan(bound.back().cost)) bound.back().cost = -std::numeric_limits<double>::infinity();
    margin = std::max(margin, std::isfinite(bound.back().error) ? bound.back().error : 0.0);
  }
  // Best-first: the least bound next (ties in exhaustive order); a
  // combination whose bound can be refined goes back at its refined bound,
  // one that cannot is evaluated (in batches).
  using Queued = std::pair<double, std::size_t>;  // bound, index in `all`
  std::priority_queue<Queued, std::vector<Queued>, std::greater<>> queue;
  for (std::size_t i = 0; i < all.size(); ++i) queue.emplace(bound[i].cost, i);
  out.cost = std::numeric_limits<double>::infinity();
  std::size_t best = all.size();
  std::vector<std::pair<std::size_t, double>> costs;  // evaluated: index, cost
  std::string failure;
  bool complete = true;
  // Beyond the best by more than both errors: cannot be the minimum.
  const auto prunable = [&](std::size_t i) {
    return best < all.size() && bound[i].cost * (1 - margin) > out.cost * (1 + margin);
  };
  std::vector<std::size_t> batch;
  const auto evaluate_batch = [&] {
    std::vector<std::optional<Result<BoundedCost>>> results(batch.size());
    parallel_for(batch.size(), options.threads,
                 [&](std::size_t k) { results[k].emplace(cost(all[batch[k]])); });
    for (std::size_t k = 0; k < batch.size(); ++k) {
      const std::size_t i = batch[k];
      ++out.evaluated;
      out.order.push_back(all[i]);
      Result<BoundedCost>& v = *results[k];
      if (!v) {
        if (failure.empty()) failure = v.status().message();
        continue;
      }
      margin = std::max(margin, v->error);
      costs.emplace_back(i, v->cost);
      if (v->cost < out.cost || (v->cost == out.cost && i < best)) {
        out.cost = v->cost;
        best = i;
      }
    }
    batch.clear();
  };
  while (true) {
    if (out_of_time()) {
      complete = false;
      break;
    }
    const bool next = !queue.empty() && !prunable(queue.top().second);
    if (!next || batch.size() == static_cast<std::size_t>(options.certified_batch)) {
      if (batch.empty()) break;  // every combination left is pruned
      evaluate_batch();
      continue;
    }
    const std::size_t i = queue.top().second;
    queue.pop();
    if (refined != nullptr) {
      if (const std::optional<BoundedCost> b = (*refined)(all[i], bound[i])) {
        if (b->cost > bound[i].cost) bound[i] = *b;  // both bound it: the larger
        margin = std::max(margin, std::isfinite(bound[i].error) ? bound[i].error : 0.0);
        queue.emplace(bound[i].cost, i);
        continue;
      }
    }
    batch.push_back(i);
  }
  out.margin = margin;
  out.pruned = total - out.evaluated;
  if (best < all.size()) out.choice = all[best];
  out.certified = complete && best < all.size();
  conclude(out, complete, failure);
  if (best == all.size()) return out;
  for (const auto& [i, v] : costs) {
    if (i != best && v <= out.cost * (1 + 2 * margin)) out.ties.push_back(all[i]);
  }
  return out;
}

CandidateOutcome outcome_of(const CandidatePath& path, const Eigen::MatrixXd& P, std::size_t slot,
                            const Eigen::Vector2d& goal,
                            const Eigen::Matrix<double, 15, 15>& current) {
  const auto o = static_cast<Eigen::Index>(15 * slot);
  CandidateOutcome out;
  out.path_length = path.length();
  out.goal_distance = (path.keyframes.back().x.p_WB.head<2>() - goal).norm();
  out.heading_change = heading_change(path);
  out.position_trace = P.block<3, 3>(o, o).trace();
  out.accel_bias_trace = P.block<3, 3>(o + 12, o + 12).trace();
  out.current_position_trace = current.block<3, 3>(0, 0).trace();
  out.current_accel_bias_trace = current.block<3, 3>(12, 12).trace();
  return out;
}

bool single_robot(PlanningMethod method) {
  return method == PlanningMethod::kShortestPath || method == PlanningMethod::kBsp ||
         method == PlanningMethod::kBspCalib;
}

AdaptiveWeightsUsed adaptive_weights_used(PlanningMethod method, bool strategic,
                                          const ObjectiveOptions& options) {
  if (options.alpha_from != AlphaFrom::kCurrentBelief) return {};
  switch (method) {
    case PlanningMethod::kShortestPath:
      return {};
    case PlanningMethod::kBsp:
      return {true, false};
    case PlanningMethod::kBspCalib:
      return {true, true};
    case PlanningMethod::kBspMr:
      return {!options.bsp_mr_fixed_weights, false};
    case PlanningMethod::kExpendableMr:
      return {strategic, false};  // the strategic robots' (1 - alpha_x)
  }
  return {};
}

double method_cost(PlanningMethod method, const std::vector<TeamMember>& team,
                   const std::vector<CandidateOutcome>& outcomes, const ObjectiveOptions& options) {
  COBSP_CHECK(outcomes.size() == team.size() && !outcomes.empty(), "one outcome per team member");
  switch (method) {
    case PlanningMethod::kShortestPath:
      return single_robot_cost(SingleRobotMethod::kShortestPath, outcomes[0], options).total();
    case PlanningMethod::kBsp:
      return single_robot_cost(SingleRobotMethod::kBsp, outcomes[0], options).total();
    case PlanningMethod::kBspCalib:
      return single_robot_cost(SingleRobotMethod::kBspCalib, outcomes[0], options).total();
    case PlanningMethod::kBspMr:
    case PlanningMethod::kExpendableMr: {
      std::vector<TeamMemberOutcome> members;
      for (std::size_t r = 0; r < outcomes.size(); ++r) {
        members.push_back({team[r].strategic, outcomes[r]});
      }
      return method == PlanningMethod::kBspMr ? bsp_mr_cost(members, options)
                                              : expendable_mr_cost(members, options);
    }
  }
  COBSP_CHECK(false, "a known planning method");
  return 0;
}

namespace {
constexpr double kUnitRoundoff = std::numeric_limits<double>::epsilon() / 2;

// Team costs are monotone in each robot's position trace when the adaptive
// weights come from the current belief (non-negative weights, the rest of
// the cost fixed by the candidate).
bool certifiable(PlanningMethod method, const DecisionOptions& options) {
  return options.certified &&
         (method == PlanningMethod::kBspMr || method == PlanningMethod::kExpendableMr) &&
         options.objective.alpha_from == AlphaFrom::kCurrentBelief &&
         (!options.objective.bsp_mr_fixed_weights || options.objective.bsp_mr_position_weight >= 0);
}

// Whether a certified search on `lower` (bounds that need no summary) can
// leave candidates unsummarised: `lower`'s least combination (the first of
// them in exhaustive order) evaluated, true when the combinations its
// bound does not prune against that cost leave some candidate out; nullopt
// when that evaluation fails or there are more than `max_combinations`
// (the caller decides without it).
std::optional<bool> zero_trace_route(const std::vector<std::size_t>& sizes, std::size_t candidates,
                                     const CombinationBound& lower, const CertifiedCost& cost,
                                     long max_combinations) {
  long total = 1;
  for (std::size_t n : sizes) {
    total *= static_cast<long>(n);
    if (n == 0 || total > max_combinations) return std::nullopt;  // the search refuses it
  }
  const std::vector<std::vector<std::size_t>> all = all_combinations(sizes);
  std::vector<double> bound;
  std::size_t least = all.size();
  for (std::size_t i = 0; i < all.size(); ++i) {
    bound.push_back(lower(all[i]).cost);
    if (bound[i] < (least < all.size() ? bound[least] : std::numeric_limits<double>::infinity())) {
      least = i;
    }
  }
  if (least == all.size()) return std::nullopt;  // no finite bound
  const auto v = cost(all[least]);
  if (!v) return std::nullopt;
  const double m = v->error;
  std::set<std::pair<std::size_t, std::size_t>> needed;  // (robot, candidate)
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (!(bound[i] * (1 - m) > v->cost * (1 + m))) {
      for (std::size_t r = 0; r < all[i].size(); ++r) needed.emplace(r, all[i][r]);
    }
  }
  return needed.size() < candidates;
}

// Every candidate's lower trace bound (its own or the copies', `kind`), on
// `threads` threads; only the robots whose trace the cost weighs need one
// (Expendable-MR: the strategic ones), for the others 0 is one. A candidate
// whose summary fails gets an infinite bound: none of its combinations can
// be evaluated (exhaustive search fails them too), so the search leaves
// them out; `unsummarised` says which and why.
Result<std::vector<std::vector<CandidateEvaluator::TraceBounds>>> trace_lower_bounds(
    const CandidateEvaluator& evaluator, const std::vector<TeamMember>& team, PlanningMethod method,
    LowerTraceBounds kind, int threads, std::string& unsummarised) {
  struct Item {
    std::size_t robot, candidate;
  };
  std::vector<Item> items;
  std::vector<std::vector<CandidateEvaluator::TraceBounds>> bounds(team.size());
  for (std::size_t r = 0; r < team.size(); ++r) {
    bounds[r].resize(evaluator.candidate_count(r));
    if (method != PlanningMethod::kBspMr && !team[r].strategic) continue;
    for (std::size_t i = 0; i < evaluator.candidate_count(r); ++i) items.push_back({r, i});
  }
  std::vector<std::optional<Result<CandidateEvaluator::TraceBounds>>> found(items.size());
  parallel_for(items.size(), threads, [&](std::size_t k) {
    const auto [r, i] = items[k];
    found[k].emplace(kind == LowerTraceBounds::kOwnSummary
                         ? evaluator.position_trace_own_lower_bound(r, i)
                         : evaluator.position_trace_lower_bound(r, i));
  });
  for (std::size_t k = 0; k < items.size(); ++k) {
    const auto [r, i] = items[k];
    if (!*found[k]) {
      if (Status own = evaluator.summary_of(r, i); !own) {
        bounds[r][i].lower = std::numeric_limits<double>::infinity();
        if (unsummarised.empty()) unsummarised = own.message();
        continue;
      }
      return found[k]->status().with_context("trace bounds of robot #" + std::to_string(r) +
                                             " candidate " + std::to_string(i));
    }
    bounds[r][i] = **found[k];
  }
  return bounds;
}

// The zero-trace bound of a combination refined step by step, as it comes
// up, by lower trace bounds of its candidates, each made once per
// candidate, the cheaper first: the noiseless one (`noiseless`; no
// summary), the own one where the candidate is summarised already, the
// known-map one (`known_map`; its future factors only, kept for its
// summary), then (`summarise`) the own one of a candidate with neither. A
// combination's bound is its cost with each counted trace at the largest
// bound made for that candidate; where one cannot be made, the first such
// error is kept in `error` (the trace stays at the others). Called from the
// search's thread only.
struct LazyTraceBounds {
  struct Bound {
    bool noiseless = false, known_map = false, own = false;  // made (or failed)
    double trace = 0, condition = 0;
  };
  using Candidate = std::pair<std::size_t, std::size_t>;  // robot, candidate
  std::vector<std::vector<Bound>> of;                     // per robot, per candidate
  std::string error;
  // The candidates given noiseless (known-map) bounds, in that order. Where
  // the last kTrial of them all needed more after all (noiseless: a
  // known-map or own bound, or a summary for an evaluation; known-map: a
  // summary), no more are made: where flights see landmarks to the end the
  // noiseless bound is a few per cent of the trace (E5 late, the thesis
  // layout) and each costs a fifth of a summary for nothing, as it does on
  // E5's routes through the known region (their trace is the IMU's noise
  // after it); where nearly every candidate is evaluated (near-ties: the
  // thesis layout) a known-map bound costs its chain for nothing (its
  // future factors are the summary's). Only which valid bounds are made
  // depends on it, never the plan.
  static constexpr std::size_t kTrial = 4;
  std::vector<Candidate> noiseless_order, known_map_order;
  bool rest_made = false;  // the own bounds of every candidate with none
  bool noiseless_pays(const CandidateEvaluator& evaluator) const {
    return pays(noiseless_order, [&](const Bound& b, std::size_t r, std::size_t i) {
      return b.known_map || b.own || evaluator.has_summary(r, i);
    });
  }
  bool known_map_pays(const CandidateEvaluator& evaluator) const {
    return pays(known_map_order, [&](const Bound&, std::size_t r, std::size_t i) {
      return evaluator.has_summary(r, i);
    });
  }

 private:
  // Whether some of the last kTrial in `order` did not need more after all.
  template <typename NeededMore>
  bool pays(const std::vector<Candidate>& order, const NeededMore& needed_more) const {
    if (order.size() < kTrial) return true;
    for (std::size_t n = order.size() - kTrial; n < order.size(); ++n) {
      const auto [r, i] = order[n];
      if (!needed_more(of[r][i], r, i)) return true;
    }
    return false;
  }
};
RefinedBound lazy_trace_bounds(const CandidateEvaluator& evaluator,
                               const std::vector<TeamMember>& team, PlanningMethod method,
                               const DecisionOptions& options,
                               const std::vector<std::vector<CandidateOutcome>>& base,
                               bool noiseless, bool known_map, bool summarise,
                               LazyTraceBounds& lazy) {
  lazy.of.resize(team.size());
  for (std::size_t r = 0; r < team.size(); ++r) lazy.of[r].resize(evaluator.candidate_count(r));
  return [&evaluator, &team, method, &options, &base, noiseless, known_map, summarise, &lazy](
             const std::vector<std::size_t>& c,
             const BoundedCost& current) -> std::optional<BoundedCost> {
    using Candidate = LazyTraceBounds::Candidate;
    // Only the traces the method counts (trace_lower_bounds' rule).
    const auto counted = [&](std::size_t r) {
      return method == PlanningMethod::kBspMr || team[r].strategic;
    };
    const auto bound = [&] {
      std::vector<CandidateOutcome> o;
      double kappa = 0;
      for (std::size_t r = 0; r < c.size(); ++r) {
        o.push_back(base[r][c[r]]);
        if (!counted(r)) continue;
        const LazyTraceBounds::Bound& b = lazy.of[r][c[r]];
        o.back().position_trace = b.trace;
        kappa = std::max(kappa, b.condition);
      }
      return BoundedCost{method_cost(method, team, o, options.objective),
                         10 * kappa * kUnitRoundoff};
    };
    const auto take = [&](LazyTraceBounds::Bound& b,
                          const Result<CandidateEvaluator::TraceBounds>& found) {
      if (!found) {
        if (lazy.error.empty()) lazy.error = found.status().message();
        return;
      }
      if (found->lower > b.trace) {
        b.trace = found->lower;
        b.condition = found->lower_condition;
      }
    };
    // This combination's counted candidates without a bound `made` says
    // they have.
    const auto without = [&](const auto& made) {
      std::vector<Candidate> wanted;
      for (std::size_t r = 0; r < c.size(); ++r) {
        if (counted(r) && !made(lazy.of[r][c[r]], r, c[r])) wanted.emplace_back(r, c[r]);
      }
      return wanted;
    };
    // Bounds of one kind for `wanted`, together on the options' threads.
    const auto make = [&](const std::vector<Candidate>& wanted, bool LazyTraceBounds::Bound::*kind,
                          const auto& find) {
      std::vector<std::optional<Result<CandidateEvaluator::TraceBounds>>> found(wanted.size());
      parallel_for(wanted.size(), options.threads, [&](std::size_t k) {
        found[k].emplace(find(wanted[k].first, wanted[k].second));
      });
      for (std::size_t k = 0; k < wanted.size(); ++k) {
        const auto [r, i] = wanted[k];
        LazyTraceBounds::Bound& b = lazy.of[r][i];
        b.*kind = true;
        take(b, *found[k]);
      }
      return bound();
    };
    const auto own = [&](std::size_t r, std::size_t i) {
      return evaluator.position_trace_own_lower_bound(r, i);
    };
    // Bounds made for its candidates since (by other combinations).
    if (const BoundedCost now = bound(); now.cost > current.cost) return now;
    const bool noiseless_pays = noiseless && lazy.noiseless_pays(evaluator);
    const bool known_map_pays = known_map && lazy.known_map_pays(evaluator);
    // The next step: a noiseless bound, one at a time.
    for (std::size_t r = 0; r < c.size() && noiseless_pays; ++r) {
      LazyTraceBounds::Bound& b = lazy.of[r][c[r]];
      if (!counted(r) || b.noiseless) continue;
      b.noiseless = true;
      lazy.noiseless_order.emplace_back(r, c[r]);
      take(b, evaluator.position_trace_noiseless_lower_bound(r, c[r]));
      return bound();
    }
    // Then the own bounds of its summarised candidates (no summary to make).
    if (const auto wanted =
            without([&](const LazyTraceBounds::Bound& b, std::size_t r, std::size_t i) {
              return b.own || !evaluator.has_summary(r, i);
            });
        !wanted.empty()) {
      return make(wanted, &LazyTraceBounds::Bound::own, own);
    }
    // Then the known-map bounds of the others (no summary): the own bound
    // where every landmark a candidate sees is known in the own bound's
    // relaxation too (E5 at keyframe 0), within a fraction of a per cent of
    // it elsewhere on E5 (the thesis layout: 0.1% at most), so no own bound
    // follows one; an evaluation does where it does not prune.
    if (known_map_pays) {
      const auto wanted = without([](const LazyTraceBounds::Bound& b, std::size_t, std::size_t) {
        return b.own || b.known_map;
      });
      if (!wanted.empty()) {
        lazy.known_map_order.insert(lazy.known_map_order.end(), wanted.begin(), wanted.end());
        return make(wanted, &LazyTraceBounds::Bound::known_map, [&](std::size_t r, std::size_t i) {
          return evaluator.position_trace_known_map_lower_bound(r, i);
        });
      }
    }
    // Then (summarise) the own bounds of the rest. Once the cheaper bounds
    // stop paying (flights that see landmarks to the end, or near-ties:
    // nearly every candidate will be summarised), of every candidate with
    // none yet, at once, so that their summaries share the threads as when
    // every own bound was made first. The same bounds for any thread count.
    if (!summarise) return std::nullopt;
    auto wanted = without([](const LazyTraceBounds::Bound& b, std::size_t, std::size_t) {
      return b.own || b.known_map;
    });
    if (wanted.empty()) return std::nullopt;
    if ((noiseless || known_map) && !lazy.rest_made && !noiseless_pays && !known_map_pays) {
      lazy.rest_made = true;
      for (std::size_t r = 0; r < lazy.of.size(); ++r) {
        for (std::size_t i = 0; i < lazy.of[r].size() && counted(r); ++i) {
          const LazyTraceBounds::Bound& b = lazy.of[r][i];
          if (!b.own && !b.noiseless && !b.known_map && i != c[r]) wanted.emplace_back(r, i);
        }
      }
    }
    return make(wanted, &LazyTraceBounds::Bound::own, own);
  };
}

// certified_search on one of two lower bounds of a combination's cost (the
// cost is monotone in the robots' position traces): its cost with every
// trace at zero (free), where that leaves candidates out; else with each
// robot's lower trace bound. Errors: 10 kappa u of the systems solved (the
// accuracy tests' bound).
Result<SearchResult> certified_plan_search(
    const CandidateEvaluator& evaluator, const std::vector<TeamMember>& team, PlanningMethod method,
    const DecisionOptions& options, const std::vector<Eigen::Matrix<double, 15, 15>>& current,
    const std::function<Result<EvaluatedCombination>(const std::vector<std::size_t>&)>& evaluate,
    const std::function<void(EvaluatedCombination)>& record) {
  std::vector<std::size_t> sizes;
  std::size_t candidates = 0;
  for (std::size_t r = 0; r < team.size(); ++r) {
    sizes.push_back(evaluator.candidate_count(r));
    candidates += evaluator.candidate_count(r);
  }
  // Every outcome with its traces 0: the cost of a combination there is a
  // lower bound (traces are >= 0, the cost monotone in them) that needs no
  // belief, so no candidate's summary.
  std::vector<std::vector<CandidateOutcome>> base(team.size());
  for (std::size_t r = 0; r < team.size(); ++r) {
    for (std::size_t i = 0; i < sizes[r]; ++i) {
      base[r].push_back(outcome_of(evaluator.candidate(r, i), Eigen::MatrixXd::Zero(15, 15), 0,
                                   team[r].goal, current[r]));
    }
  }
  const auto lower_at_zero = [&](const std::vector<std::size_t>& c) {
    std::vector<CandidateOutcome> o;
    for (std::size_t r = 0; r < c.size(); ++r) o.push_back(base[r][c[r]]);
    return BoundedCost{method_cost(method, team, o, options.objective), 0.0};
  };
  // Evaluations are kept: the first one below is asked for again by the
  // search it decides.
  std::mutex mutex;
  std::map<std::vector<std::size_t>, BoundedCost> evaluated;
  const auto cost = [&](const std::vector<std::size_t>& c) -> Result<BoundedCost> {
    {
      const std::lock_guard<std::mutex> lock(mutex);
      if (const auto it = evaluated.find(c); it != evaluated.end()) return it->second;
    }
    auto e = evaluate(c);
    if (!e) return e.status();
    e->cost = method_cost(method, team, e->outcomes, options.objective);
    const BoundedCost v{e->cost, 10 * e->condition * kUnitRoundoff};
    record(std::move(*e));
    const std::lock_guard<std::mutex> lock(mutex);
    evaluated.emplace(c, v);
    return v;
  };
  // Which bounds: the combination lowest at zero traces is evaluated; where
  // the combinations those bounds cannot prune against it leave some
  // candidate out (Expendable-MR: the strategic robot's longer routes; late
  // in a flight, most of both robots'), the search runs on them alone and
  // never summarises the others. Otherwise the trace lower bounds below
  // (options.lower_trace_bounds), which need the summary of every candidate
  // whose trace counts (the copies': of every candidate).
  const bool own_bounds = options.own_bounds_max_prior > 0 &&
                          evaluator.prior_dimension() <= options.own_bounds_max_prior;
  // The noiseless bounds only where candidates are summarised for their
  // bounds: on traces at zero a candidate is summarised for an evaluation
  // soon after its noiseless bound, which then spared nothing (E5 keyframe
  // 60, BSP-MR: 28 made for one summary fewer, 8% slower). The known-map
  // ones on both routes: on traces at zero they prune where the traces at
  // zero do not, and where they do not the summary reuses their future
  // factors (E5 keyframe 60, BSP-MR: 69 -> 41 evaluations, 30 -> 16
  // summaries).
  const auto lazy_search = [&](bool summarise, const char* bounds) {
    LazyTraceBounds lazy;
    const RefinedBound refined = lazy_trace_bounds(evaluator, team, method, options, base,
                                                   options.noiseless_bounds && summarise,
                                                   options.known_map_bounds, summarise, lazy);
    SearchResult out =
        certified_search(sizes, lower_at_zero, cost, options, own_bounds ? &refined : nullptr);
    out.bounds = bounds;
    out.noiseless_bounds = static_cast<long>(lazy.noiseless_order.size());
    out.known_map_bounds = static_cast<long>(lazy.known_map_order.size());
    if (!lazy.error.empty()) {
      out.message += (out.message.empty() ? "" : "; ") +
                     ("trace bounds left at zero where they failed: " + lazy.error);
    }
    return out;
  };
  if (const auto route =
          zero_trace_route(sizes, candidates, lower_at_zero, cost, options.max_certified)) {
    if (*route) return lazy_search(false, "traces at zero");
  }
  // The own bounds made as combinations need them, after the cheaper ones.
  if (own_bounds && (options.noiseless_bounds || options.known_map_bounds) &&
      options.lower_trace_bounds == LowerTraceBounds::kOwnSummary) {
    return lazy_search(true, "own trace bounds");
  }
  std::string unsummarised;
  auto found = trace_lower_bounds(evaluator, team, method, options.lower_trace_bounds,
                                  options.threads, unsummarised);
  if (!found) return found.status();
  const auto& bounds = *found;
  const auto lower = [&](const std::vector<std::size_t>& c) {
    std::vector<CandidateOutcome> o;
    double kappa = 0;
    for (std::size_t r = 0; r < c.size(); ++r) {
      o.push_back(base[r][c[r]]);
      o.back().position_trace = bounds[r][c[r]].lower;
      kappa = std::max(kappa, bounds[r][c[r]].lower_condition);
    }
    return BoundedCost{method_cost(method, team, o, options.objective), 10 * kappa * kUnitRoundoff};
  };
  SearchResult out = certified_search(sizes, lower, cost, options);
  out.bounds = options.lower_trace_bounds == LowerTraceBounds::kOwnSummary ? "own trace bounds"
                                                                           : "trace lower bounds";
  if (!unsummarised.empty()) {
    out.message += (out.message.empty() ? "" : "; ") +
                   ("some failed (left out by their bounds): " + unsummarised);
  }
  return out;
}

// Each robot's outcome in a combination with joint final covariance P.
std::vector<CandidateOutcome> outcomes_of(
    const CandidateEvaluator& evaluator, const std::vector<TeamMember>& team,
    const std::vector<std::size_t>& c, const Eigen::MatrixXd& P,
    const std::vector<Eigen::Matrix<double, 15, 15>>& current) {
  std::vector<CandidateOutcome> out;
  for (std::size_t r = 0; r < c.size(); ++r) {
    out.push_back(outcome_of(evaluator.candidate(r, c[r]), P, r, team[r].goal, current[r]));
  }
  return out;
}

// plan() on the fast evaluator (other null), or plan_with() on another.
Result<TeamPlan> plan_on(const CandidateEvaluator& evaluator, const std::vector<TeamMember>& team,
                         PlanningMethod method, const DecisionOptions& options,
                         const FinalCovariance* other) {
  if (Status s = options.validate(); !s) return s;
  if (team.size() != evaluator.robot_count()) {
    return invalid_argument("plan: " + std::to_string(team.size()) + " team members for " +
                            std::to_string(evaluator.robot_count()) + " robots");
  }
  if (single_robot(method) && team.size() != 1) {
    return invalid_argument(std::string("plan: ") + to_string(method) + " plans a single robot");
  }
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::size_t> sizes;
  for (std::size_t r = 0; r < team.size(); ++r) sizes.push_back(evaluator.candidate_count(r));
  std::vector<Eigen::Matrix<double, 15, 15>> current;
  for (std::size_t r = 0; r < team.size(); ++r) current.push_back(evaluator.current_covariance(r));
  auto evaluate = [&](const std::vector<std::size_t>& c) -> Result<EvaluatedCombination> {
    EvaluatedCombination out{c, {}, 0.0, 0.0};
    if (method == PlanningMethod::kShortestPath) {  // no belief needed
      out.outcomes.push_back(outcome_of(evaluator.candidate(0, c[0]), Eigen::MatrixXd::Zero(15, 15),
                                        0, team[0].goal, current[0]));
      return out;
    }
    if (other != nullptr) {
      auto P = (*other)(c);
      if (!P) return P.status();
      out.outcomes = outcomes_of(evaluator, team, c, *P, current);
      return out;
    }
    auto P = evaluator.final_covariance(c);
    if (!P) return P.status();
    out.outcomes = outcomes_of(evaluator, team, c, P->covariance, current);
    out.condition = P->condition;
    return out;
  };
  TeamPlan out;
  // Called from the search's threads: each evaluation is recorded by its
  // combination and listed in search order afterwards.
  std::mutex mutex;
  std::map<std::vector<std::size_t>, EvaluatedCombination> recorded;
  auto cost = [&](const std::vector<std::size_t>& c) -> Result<double> {
    auto e = evaluate(c);
    if (!e) return e.status();
    e->cost = method_cost(method, team, e->outcomes, options.objective);
    const double v = e->cost;
    const std::lock_guard<std::mutex> lock(mutex);
    recorded.insert_or_assign(c, std::move(*e));
    return v;
  };
  if (other == nullptr && certifiable(method, options)) {
    auto searched = certified_plan_search(evaluator, team, method, options, current, evaluate,
                                          [&](EvaluatedCombination e) {
                                            const std::lock_guard<std::mutex> lock(mutex);
                                            const std::vector<std::size_t> c = e.choice;
                                            recorded.insert_or_assign(c, std::move(e));
                                          });
    if (searched) {
      out.search = std::move(*searched);
    } else {  // bounds unavailable: searched without them, and said so
      out.search = search_combinations(sizes, cost, options);
      out.search.message += (out.search.message.empty() ? "" : "; ") +
                            ("not certified: " + searched.status().message());
    }
  } else {
    out.search = search_combinations(sizes, cost, options);
  }
  for (const std::vector<std::size_t>& c : out.search.order) {
    if (auto it = recorded.find(c); it != recorded.end()) out.evaluated.push_back(it->second);
  }
  // The chosen combination was evaluated by the search: its outcomes are
  // recorded (not evaluated a second time).
  if (!out.search.choice.empty()) out.outcomes = recorded.at(out.search.choice).outcomes;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}
}  // namespace

Result<TeamPlan> plan(const CandidateEvaluator& evaluator, const std::vector<TeamMember>& team,
                      PlanningMethod method, const DecisionOptions& options) {
  return plan_on(evaluator, team, method, options, nullptr);
}

Result<TeamPlan> plan_with(const CandidateEvaluator& evaluator, const std::vector<TeamMember>& team,
                           PlanningMethod method, const DecisionOptions& options,
                           const FinalCovariance& covariance) {
  return plan_on(evaluator, team, method, options, &covariance);
}

Result<double> combination_cost(const CandidateEvaluator& evaluator,
                                const std::vector<TeamMember>& team, PlanningMethod method,
                                const ObjectiveOptions& options,
                                const std::vector<std::size_t>& choice,
                                const FinalCovariance& covariance) {
  if (team.size() != evaluator.robot_count() || choice.size() != team.size()) {
    return invalid_argument("combination cost: " + std::to_string(choice.size()) + " indices and " +
                            std::to_string(team.size()) + " team members for " +
                            std::to_string(evaluator.robot_count()) + " robots");
  }
  for (std::size_t r = 0; r < choice.size(); ++r) {
    if (choice[r] >= evaluator.candidate_count(r)) {
      return invalid_argument("combination cost: robot #" + std::to_string(r) +
                              " has no candidate " + std::to_string(choice[r]));
    }
  }
  auto P = covariance(choice);
  if (!P) return P.status();
  std::vector<Eigen::Matrix<double, 15, 15>> current;
  for (std::size_t r = 0; r < team.size(); ++r) current.push_back(evaluator.current_covariance(r));
  return method_cost(method, team, outcomes_of(evaluator, team, choice, *P, current), options);
}

const char* to_string(DecisionAgreement::Verdict verdict) {
  switch (verdict) {
    case DecisionAgreement::Verdict::kSame:
      return "same";
    case DecisionAgreement::Verdict::kTie:
      return "tie";
    case DecisionAgreement::Verdict::kOtherWrong:
      return "other wrong";
    case DecisionAgreement::Verdict::kDecisionWrong:
      return "decision wrong";
  }
  return "?";
}

Result<DecisionAgreement> compare_decisions(const CandidateEvaluator& evaluator,
                                            const std::vector<TeamMember>& team,
                                            PlanningMethod method, const ObjectiveOptions& options,
                                            const TeamPlan& decision, const TeamPlan& other,
                                            const FinalCovariance& reference) {
  if (decision.search.choice.empty() || other.search.choice.empty()) {
    return invalid_argument("compare decisions: a plan without a choice");
  }
  // Only a finished exhaustive search is a check (one cut short by its time
  // limit may not have met the optimum, even when it chose the same).
  if (other.search.status != PlanStatus::kSolved || !other.search.exhaustive) {
    return invalid_argument(
        std::string("compare decisions: the other plan is not a complete exhaustive search (") +
        to_string(other.search.status) +
        (other.search.message.empty() ? "" : ": " + other.search.message) + ")");
  }
  DecisionAgreement out;
  out.other_choice = other.search.choice;
  if (decision.search.choice == other.search.choice) return out;
  const auto cost_of = [&](const std::vector<std::size_t>& c) {
    return combination_cost(evaluator, team, method, options, c, reference);
  };
  auto mine = cost_of(decision.search.choice);
  if (!mine) return mine.status().with_context("compare decisions: the decision's reference cost");
  auto theirs = cost_of(other.search.choice);
  if (!theirs) return theirs.status().with_context("compare decisions: the other's reference cost");
  // The other evaluator's own costs of both choices, from its plan (both
  // were evaluated by its exhaustive search).
  const auto evaluated_cost = [&](const std::vector<std::size_t>& c) -> Result<double> {
    for (const EvaluatedCombination& e : other.evaluated) {
      if (e.choice == c) return e.cost;
    }
    return invalid_argument(
        "compare decisions: the other plan did not evaluate the decision's "
        "choice (not an exhaustive search)");
  };
  auto other_mine = evaluated_cost(decision.search.choice);
  if (!other_mine) return other_mine.status();
  if (!std::isfinite(*mine) || !std::isfinite(*theirs) || !std::isfinite(*other_mine)) {
    return invalid_argument("compare decisions: a cost is not finite");
  }
  // Relative to the larger cost (both 0: equal, a tie).
  const double scale = std::max(std::abs(*mine), std::abs(*theirs));
  const auto relative = [&](double d) { return scale > 0 ? d / scale : 0.0; };
  out.reference_gap = relative(*mine - *theirs);
  out.other_error =
      relative(std::max(std::abs(*other_mine - *mine), std::abs(other.search.cost - *theirs)));
  // The decision's margin bounds each cost's error; the reference's
  // own (long double) is a thousandth of that.
  if (std::abs(out.reference_gap) <= 2 * decision.search.margin) {
    out.verdict = DecisionAgreement::Verdict::kTie;
  } else {
    out.verdict = out.reference_gap < 0 ? DecisionAgreement::Verdict::kOtherWrong
                                        : DecisionAgreement::Verdict::kDecisionWrong;
  }
  return out;
}

}  // namespace cobsp::planning
