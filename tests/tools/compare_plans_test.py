#!/usr/bin/env python3
"""tools/compare_plans.py on plans whose verdicts are known by hand.

usage: compare_plans_test.py TOOL   (exit code 0 when every check holds)
"""
import copy
import json
import os
import subprocess
import sys
import tempfile


def team_plan(cost, lengths, alternatives):
    return {"robots": [1, 2], "keyframe": 0, "cost": cost, "families": ["straight", "via known"],
            "predicted": [{"path_length_m": p, "position_sigma_m": 1.0} for p in lengths],
            "alternatives": [{"cost": cost + 1 + k, "candidates": [{"index": i} for i in a]}
                             for k, a in enumerate(alternatives)],
            "evaluated": 3, "pruned": 1, "setup_seconds": 0.1, "search_seconds": 0.2}


def write(root, plans):
    d = os.path.join(root, "full", "BSP-MR")
    os.makedirs(d)
    with open(os.path.join(d, "plans.json"), "w") as f:
        json.dump([plans], f)  # one run


def run(tool, a, b, *flags):
    out = subprocess.run([sys.executable, tool, a, b, *flags], capture_output=True, text=True)
    return out.returncode, json.loads(out.stdout)["total"] if out.stdout else {}


def main(tool):
    failures = []

    def check(what, got, want):
        if got != want:
            failures.append(f"{what}: {got!r} != {want!r}")

    base = [team_plan(100.0, [1000.0, 1200.0], [[0, 1], [1, 0]]),
            team_plan(50.0, [500.0, 600.0], [[2, 2]])]
    rounded = copy.deepcopy(base)  # the last bits of the cost and a path length differ
    rounded[0]["cost"] = 100.0 * (1 + 1e-12)
    rounded[1]["predicted"][0]["path_length_m"] = 500.0 * (1 + 1e-9)
    rounded[0]["alternatives"].reverse()  # exact ties may come in either order
    rerouted = copy.deepcopy(base)
    rerouted[1]["predicted"][1]["path_length_m"] = 650.0  # another route
    with tempfile.TemporaryDirectory() as root:
        dirs = {}
        for name, plans in [("base", base), ("rounded", rounded), ("rerouted", rerouted)]:
            dirs[name] = os.path.join(root, name)
            write(dirs[name], plans)
        rc, total = run(tool, dirs["base"], dirs["base"])
        check("the same run: exit", rc, 0)
        check("the same run: identical", total.get("identical"), 2)
        rc, total = run(tool, dirs["rounded"], dirs["base"])
        check("rounded: exit without --routes", rc, 1)
        check("rounded: identical", total.get("identical"), 0)
        check("rounded: same routes", total.get("same_routes"), 2)
        rc, total = run(tool, dirs["rounded"], dirs["base"], "--routes")
        check("rounded: exit with --routes", rc, 0)
        cost_difference = total.get("max_relative_cost_difference", 0)
        if not 5e-13 < cost_difference < 2e-12:
            failures.append(f"rounded: max relative cost difference {cost_difference}")
        rc, total = run(tool, dirs["rerouted"], dirs["base"], "--routes")
        check("rerouted: exit with --routes", rc, 1)
        check("rerouted: same routes", total.get("same_routes"), 1)
    for f in failures:
        print("FAIL", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
