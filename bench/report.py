#!/usr/bin/env python3
"""Turns cobsp_transport_bench JSON output into the docs/performance.md table.

usage: bench/report.py bench.json
Ratios are cobsp API / raw vendor, from medians measured in the same run.
"""
import json
import sys


def main(path):
    with open(path) as f:
        data = json.load(f)
    medians = {}
    for b in data["benchmarks"]:
        if b.get("aggregate_name") != "median":
            continue
        # RoundTrip2KB/<where>/<backend>/<impl>/iterations:.../repeats:...
        parts = b["run_name"].split("/")
        where, backend, impl = parts[1], parts[2], parts[3]
        medians[(where, backend, impl)] = b["real_time"]
    print("| where | backend | raw vendor (µs) | cobsp API (µs) | API / raw |")
    print("|---|---|---:|---:|---:|")
    for where in ("in_process", "cross_process"):
        for backend in ("fastdds", "cyclonedds"):
            raw = medians.get((where, backend, "raw_vendor"))
            api = medians.get((where, backend, "cobsp_api"))
            if raw is None or api is None:
                continue
            print(f"| {where.replace('_', ' ')} | {backend} | {raw:.1f} | "
                  f"{api:.1f} | {api / raw:.2f} |")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
