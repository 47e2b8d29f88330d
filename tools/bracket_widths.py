#!/usr/bin/env python3
"""How wide exact brackets on a team decision would be (issue 20, item 1).

usage: tools/bracket_widths.py [--csv FILE] RESULTS_DIR...
RESULTS_DIR: what `cobsp sim` / `cobsp run` wrote for a scenario with --plan
and --exhaustive (every <variant>/<method>/plans.json below it is read; the
default certified search lists only the combinations it evaluated).

For every two-robot plan with its evaluated combinations (plans.json's
`alternatives`: cost and per-robot outcome of each (i, j), i robot 1's
candidate, j robot 2's), per robot-1 candidate i:

  lo_i = min_j cost(i, j), hi_i = max_j cost(i, j), spread_i = hi_i - lo_i
  trace spread_i = (max_j - min_j) / min_j of robot 1's own predicted
                   position trace (how much robot 2's choice moves it)

spread_i is the narrowest bracket any bound on candidate i's cost could
have whose two ends hold for every j (an upper bound with robot 2 absent is
at least hi_i, a relaxation's lower bound at most lo_i). Against it the
gap: between the best combination's cost c* and the best cost of any other
robot-1 candidate. Candidates that brackets this narrow could not prune:
those with lo_i <= min_k hi_k (the best upper bound); real bounds are
wider, so the count is a floor. The same per robot-2 candidate j.

Combinations: a bound per combination from per-robot brackets. BSP-MR's
cost is a sum of per-robot terms f_r = path + distance left + position
trace (checked on every alternative against its recorded cost), so
cost(i, j) lies in [lo1(i) + lo2(j), hi1(i) + hi2(j)] with lo1(i) =
min_j f1(i, j) and so on; Expendable-MR's is robot 1's brackets of the
whole cost. A combination survives when its lower end is at most the
least upper end: what brackets this narrow would still evaluate.

Prints a JSON summary per (variant, method) and over all; --csv writes one
row per plan.
"""
import csv
import glob
import json
import os
import statistics
import sys


def position_trace(candidate):
    return 3.0 * candidate["position_sigma_m"] ** 2


def analyse(plan):
    """Per-plan numbers, or None when the plan is not a 2-robot exhaustive one."""
    alts = plan.get("alternatives") or []
    if not alts or len(alts[0]["candidates"]) != 2:
        return None
    cost, trace, terms = {}, {}, {}
    for a in alts:
        i, j = (c["index"] for c in a["candidates"])
        cost[(i, j)] = a["cost"]
        trace[(i, j)] = [position_trace(c) for c in a["candidates"]]
        terms[(i, j)] = [c["path_length_m"] + c["goal_distance_m"] + position_trace(c)
                         for c in a["candidates"]]
    first = sorted({i for i, _ in cost})
    second = sorted({j for _, j in cost})
    best = min(cost.values())

    def brackets(robot, mine, theirs, at):
        lo, hi, tr_spread = {}, {}, {}
        for m in mine:
            values = [cost[at(m, t)] for t in theirs if at(m, t) in cost]
            traces = [trace[at(m, t)][robot] for t in theirs if at(m, t) in trace]
            if not values:
                continue
            lo[m], hi[m] = min(values), max(values)
            tr_spread[m] = (max(traces) - min(traces)) / max(min(traces), 1e-300)
        best_upper = min(hi.values())
        survivors = sum(1 for m in lo if lo[m] <= best_upper)
        ordered = sorted(lo.values())
        gap = ordered[1] - ordered[0] if len(ordered) > 1 else float("inf")
        spreads = [hi[m] - lo[m] for m in lo]
        return {
            "candidates": len(lo),
            "gap": gap,
            "spread_median": statistics.median(spreads),
            "spread_max": max(spreads),
            "trace_spread_median": statistics.median(tr_spread.values()),
            "trace_spread_max": max(tr_spread.values()),
            "survivors": survivors,
        }

    # Per-robot terms when they add up to the cost (BSP-MR), else robot 1
    # carries the whole cost (Expendable-MR: the others' terms are robot 1's
    # uncertainty).
    separable = all(abs(sum(terms[k]) - cost[k]) <= 1e-9 * abs(cost[k]) for k in cost)
    if not separable:
        terms = {k: [cost[k], 0.0] for k in cost}

    def ends(robot, mine, theirs, at):
        lo, hi = {}, {}
        for m in mine:
            values = [terms[at(m, t)][robot] for t in theirs if at(m, t) in terms]
            lo[m], hi[m] = min(values), max(values)
        return lo, hi

    lo1, hi1 = ends(0, first, second, lambda m, t: (m, t))
    lo2, hi2 = ends(1, second, first, lambda m, t: (t, m))
    best_upper = min(hi1[i] + hi2[j] for i, j in cost)
    surviving = sum(1 for i, j in cost if lo1[i] + lo2[j] <= best_upper)

    def own(lo, hi):  # a robot's own term: its spread against its gaps
        spreads = [hi[m] - lo[m] for m in lo]
        ordered = sorted(lo.values())
        return {"own_spread_median": statistics.median(spreads), "own_spread_max": max(spreads),
                "own_gap": ordered[1] - ordered[0] if len(ordered) > 1 else float("inf")}

    r1 = brackets(0, first, second, lambda m, t: (m, t))
    r2 = brackets(1, second, first, lambda m, t: (t, m))
    if separable:
        r1.update(own(lo1, hi1))
        r2.update(own(lo2, hi2))
    return {
        "keyframe": plan["keyframe"],
        "separable": separable,
        "combinations_surviving": surviving,
        "combinations": len(cost),
        "best_cost": best,
        "robot1": r1,
        "robot2": r2,
    }


def summarise(rows):
    def of(robot, key):
        return [r[robot][key] for r in rows]

    surviving = [r["combinations_surviving"] / r["combinations"] for r in rows]
    out = {"plans": len(rows),
           "combinations": max(r["combinations"] for r in rows),
           "separable": all(r["separable"] for r in rows),
           "plans_with_fewer_combinations": sum(
               1 for r in rows if r["combinations"] < max(q["combinations"] for q in rows)),
           "surviving_median": statistics.median(r["combinations_surviving"] for r in rows),
           "surviving_max": max(r["combinations_surviving"] for r in rows),
           "surviving_fraction_median": statistics.median(surviving),
           "surviving_fraction_max": max(surviving)}
    for robot in ("robot1", "robot2"):
        gaps = [g for g in of(robot, "gap") if g != float("inf")]
        ratio = [r[robot]["spread_max"] / r[robot]["gap"] for r in rows
                 if 0 < r[robot]["gap"] < float("inf")]
        out[robot] = {
            "gap_median": statistics.median(gaps) if gaps else None,
            "spread_median": statistics.median(of(robot, "spread_median")),
            "spread_max": max(of(robot, "spread_max")),
            "widest_spread_over_gap_median": statistics.median(ratio) if ratio else None,
            "trace_spread_median": statistics.median(of(robot, "trace_spread_median")),
            "trace_spread_max": max(of(robot, "trace_spread_max")),
            "survivors_median": statistics.median(of(robot, "survivors")),
            "survivors_max": max(of(robot, "survivors")),
            "candidates": max(of(robot, "candidates")),
        }
        if all("own_gap" in r[robot] for r in rows):
            out[robot]["own_spread_median"] = statistics.median(of(robot, "own_spread_median"))
            out[robot]["own_spread_max"] = max(of(robot, "own_spread_max"))
            out[robot]["own_gap_median"] = statistics.median(of(robot, "own_gap"))
    return out


def main(argv):
    csv_path = None
    if len(argv) >= 2 and argv[0] == "--csv":
        csv_path, argv = argv[1], argv[2:]
    if not argv:
        sys.exit(__doc__)
    groups = {}
    for root in argv:
        files = sorted(glob.glob(os.path.join(root, "**", "plans.json"), recursive=True))
        if not files:
            sys.exit(f"bracket_widths.py: no plans.json below '{root}'")
        for path in files:
            method = os.path.basename(os.path.dirname(path))
            variant = os.path.basename(os.path.dirname(os.path.dirname(path)))
            with open(path) as f:
                runs = json.load(f)
            for run, plans in enumerate(runs):
                for plan in plans:
                    row = analyse(plan)
                    if row is not None:
                        row.update(variant=variant, method=method, run=run)
                        groups.setdefault((variant, method), []).append(row)
    if not groups:
        sys.exit("bracket_widths.py: no two-robot plan with alternatives found")
    every = [r for rows in groups.values() for r in rows]
    summary = {f"{v}/{m}": summarise(rows) for (v, m), rows in sorted(groups.items())}
    for method in sorted({m for _, m in groups}):
        summary[f"all/{method}"] = summarise([r for r in every if r["method"] == method])
    print(json.dumps(summary, indent=1))
    if csv_path:
        fields = ["variant", "method", "run", "keyframe", "combinations", "best_cost",
                  "separable", "combinations_surviving"]
        per = ["candidates", "gap", "spread_median", "spread_max", "trace_spread_median",
               "trace_spread_max", "survivors"]
        with open(csv_path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(fields + [f"{r}_{k}" for r in ("robot1", "robot2") for k in per])
            for r in every:
                w.writerow([r[k] for k in fields] +
                           [r[robot][k] for robot in ("robot1", "robot2") for k in per])


if __name__ == "__main__":
    main(sys.argv[1:])
