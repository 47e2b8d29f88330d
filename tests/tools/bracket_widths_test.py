#!/usr/bin/env python3
"""tools/bracket_widths.py on plans whose brackets are known by hand.

usage: bracket_widths_test.py TOOL   (exit code 0 when every check holds)
"""
import json
import math
import os
import subprocess
import sys
import tempfile


def outcome(index, path, trace):
    return {"index": index, "family": "f", "path_length_m": path, "goal_distance_m": 0.0,
            "position_sigma_m": math.sqrt(trace / 3.0), "accel_bias_sigma_mg": 0.1}


def write_plans(root, method, alternatives):
    d = os.path.join(root, "v", method)
    os.makedirs(d)
    plan = {"keyframe": 0, "alternatives": alternatives}
    with open(os.path.join(d, "plans.json"), "w") as f:
        json.dump([[plan]], f)


def main(tool):
    failures = []

    def check(what, got, want):
        if not math.isclose(got, want, rel_tol=1e-9, abs_tol=1e-12):
            failures.append(f"{what}: {got} != {want}")

    path1, path2 = [100.0, 110.0], [200.0, 205.0]
    t1 = {(0, 0): 10.0, (0, 1): 12.0, (1, 0): 1.0, (1, 1): 2.0}
    t2 = {(0, 0): 5.0, (0, 1): 6.0, (1, 0): 5.0, (1, 1): 7.0}
    with tempfile.TemporaryDirectory() as root:
        # BSP-MR-like: the cost is the sum of the robots' own terms.
        separable = [{"cost": path1[i] + t1[(i, j)] + path2[j] + t2[(i, j)],
                      "candidates": [outcome(i, path1[i], t1[(i, j)]),
                                     outcome(j, path2[j], t2[(i, j)])]}
                     for i in range(2) for j in range(2)]
        write_plans(os.path.join(root, "a"), "BSP-MR", separable)
        # Expendable-MR-like: the cost is not the sum (robot 1 carries it).
        whole = [dict(a, cost=a["cost"] + 1000.0 * i) for a, i in
                 zip(separable, [0, 0, 1, 1])]
        write_plans(os.path.join(root, "b"), "Expendable-MR", whole)
        run = subprocess.run([sys.executable, tool, os.path.join(root, "a"),
                              os.path.join(root, "b")], capture_output=True, text=True)
        if run.returncode != 0:
            print(run.stderr)
            return 1
        out = json.loads(run.stdout)
    a = out["v/BSP-MR"]
    # f1 = [[110, 112], [111, 112]], f2 = [[205, 211], [205, 212]]: the least
    # upper end 112 + 205 = 317; lower ends 315, 321, 316, 322.
    if a["separable"] is not True:
        failures.append("BSP-MR-like plan not found separable")
    check("BSP-MR surviving", a["surviving_median"], 2)
    r1 = a["robot1"]
    check("robot 1 gap", r1["gap_median"], 1.0)             # 316 - 315
    check("robot 1 spread", r1["spread_median"], 8.0)       # 323 - 315, 324 - 316
    check("robot 1 survivors", r1["survivors_median"], 2)   # both below 323
    check("robot 1 own spread", r1["own_spread_median"], 1.5)  # 2 and 1
    check("robot 1 own gap", r1["own_gap_median"], 1.0)        # 111 - 110
    check("robot 1 trace spread", r1["trace_spread_median"], 0.6)  # 0.2 and 1.0
    check("robot 1 trace spread max", r1["trace_spread_max"], 1.0)
    b = out["v/Expendable-MR"]
    # costs [[315, 323], [1316, 1324]]: robot 1's candidate 1 is pruned.
    if b["separable"] is not False:
        failures.append("Expendable-MR-like plan found separable")
    check("Expendable-MR robot 1 survivors", b["robot1"]["survivors_median"], 1)
    check("Expendable-MR surviving", b["surviving_median"], 2)  # the winner's row
    check("Expendable-MR gap", b["robot1"]["gap_median"], 1001.0)
    for f in failures:
        print("bracket_widths_test:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
