#!/usr/bin/env python3
"""Team plans of two cobsp-sim runs of the same scenario, plan by plan.

Usage: compare_plans.py CERTIFIED_DIR EXHAUSTIVE_DIR [--command TEXT] [--out FILE.json]

Each DIR is a cobsp-sim --out directory (VARIANT/METHOD/plans.json). A plan is
identical when the chosen routes' predictions and the cost are equal to the
bit; it has the same route when the chosen families, the routes' lengths
(within 1e-6 relative: a closed loop whose estimator rounds differently flies
a few micrometres apart) and the alternatives' candidates are equal,
whatever the cost's last bits (max_relative_cost_difference says how far). Per variant and method, and in total: team plans, identical, the bounds
each certified search used, candidates summarised, combinations evaluated (of
all), planning seconds (evaluator set-up and search, not the naive check), and
the naive evaluator's verdicts where the run checked them (--check-naive).
Exit status 1 when some plan differs (with --routes: some route) or some naive
verdict is not "same".
"""
import argparse
import collections
import json
import pathlib
import sys


def team_plans(directory):
    """{(variant, method): [plan, ...]} of the plans with more than one robot."""
    out = {}
    for path in sorted(pathlib.Path(directory).glob("*/*/plans.json")):
        plans = []
        for run in json.loads(path.read_text()):
            plans.extend(p for p in run if len(p.get("robots", [])) > 1)
        out[(path.parent.parent.name, path.parent.name)] = plans
    return out


def same(a, b):
    return a["cost"] == b["cost"] and a["predicted"] == b["predicted"]


def same_route(a, b):
    def close(u, v):
        return abs(u - v) <= 1e-6 * max(1.0, abs(u))

    def alternatives(p):  # as a set: exact ties may come in either order
        return sorted([c["index"] for c in alt["candidates"]] for alt in p.get("alternatives", []))

    return (a["families"] == b["families"] and len(a["predicted"]) == len(b["predicted"])
            and all(close(x["path_length_m"], y["path_length_m"])
                    for x, y in zip(a["predicted"], b["predicted"]))
            and alternatives(a) == alternatives(b))


def summary(certified, exhaustive):
    s = collections.Counter()
    s["team_plans"] = len(certified)
    if len(certified) != len(exhaustive):
        s["plan_count_differs"] = 1
    s["identical"] = sum(same(a, b) for a, b in zip(certified, exhaustive))
    s["same_routes"] = sum(same_route(a, b) for a, b in zip(certified, exhaustive))
    for p in certified:
        s["bounds: " + (p.get("bounds") or "none")] += 1
        s["summarised"] += p.get("summarised", 0)
        s["evaluated"] += p["evaluated"]
        s["of"] += p["evaluated"] + p["pruned"]
        if "naive_check" in p:
            s["naive: " + p["naive_check"]["verdict"]] += 1
    out = dict(s)
    out["max_relative_cost_difference"] = max(
        (abs(a["cost"] - b["cost"]) / abs(b["cost"]) for a, b in zip(certified, exhaustive)
         if b["cost"] != 0), default=0.0)
    out["planning_s_certified"] = round(
        sum(p["setup_seconds"] + p["search_seconds"] for p in certified), 2)
    out["planning_s_exhaustive"] = round(
        sum(p["setup_seconds"] + p["search_seconds"] for p in exhaustive), 2)
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("certified")
    parser.add_argument("exhaustive")
    parser.add_argument("--command", default="", help="the runs' command, recorded")
    parser.add_argument("--out", help="write the summary here (JSON)")
    parser.add_argument("--routes", action="store_true",
                        help="fail only where a route differs, not where the cost's bits do")
    args = parser.parse_args()
    a, b = team_plans(args.certified), team_plans(args.exhaustive)
    if not a or sorted(a) != sorted(b):
        print(f"compare_plans: the runs hold different variants/methods: {sorted(a)} vs {sorted(b)}",
              file=sys.stderr)
        return 2
    per = {f"{v}/{m}": summary(a[(v, m)], b[(v, m)]) for v, m in sorted(a)}
    total = collections.Counter()
    for s in per.values():
        total.update({k: v for k, v in s.items() if k != "max_relative_cost_difference"})
    total["max_relative_cost_difference"] = max(
        s["max_relative_cost_difference"] for s in per.values())
    total = {k: round(v, 2) if isinstance(v, float) and k != "max_relative_cost_difference" else v
             for k, v in total.items()}
    result = {"command": args.command, "per_variant_method": per, "total": total}
    text = json.dumps(result, indent=1)
    if args.out:
        pathlib.Path(args.out).write_text(text + "\n")
    print(text)
    agreeing = total.get("same_routes" if args.routes else "identical", 0)
    bad = agreeing != total.get("team_plans", 0) or "plan_count_differs" in total
    bad = bad or any(k.startswith("naive: ") and k != "naive: same" for k in total)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
