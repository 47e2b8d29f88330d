#!/usr/bin/env python3
"""Turns cobsp_transport_bench JSON output into the docs/performance.md table.

usage: bench/report.py bench.json   (transport.json, or transport_veth.json:
the cross-process rows over a veth link, bench/run_all.sh transport_veth)
Ratios are cobsp API / raw vendor, from medians measured in the same run;
one table per payload (the ~2 KB Belief, a keyframe's MeasurementBatch), the
batch's with its hop (half the round trip).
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
        # RoundTrip<payload>/<where>/<backend>/<impl>/iterations:.../repeats:...
        parts = b["run_name"].split("/")
        payload, where, backend, impl = parts[0], parts[1], parts[2], parts[3]
        medians[(payload, where, backend, impl)] = b["real_time"]
    for payload, title in (("RoundTrip2KB", "Belief (~2 KB), round trip"),
                           ("RoundTripBatch", "MeasurementBatch, round trip and hop")):
        if not any(k[0] == payload for k in medians):
            continue
        print(f"\n{title}\n")
        hop = payload == "RoundTripBatch"
        print("| where | backend | raw vendor (µs) | cobsp API (µs) | API / raw |"
              + (" hop, cobsp API (µs) |" if hop else ""))
        print("|---|---|---:|---:|---:|" + ("---:|" if hop else ""))
        for where in ("in_process", "cross_process", "veth"):
            for backend in ("fastdds", "cyclonedds"):
                raw = medians.get((payload, where, backend, "raw_vendor"))
                api = medians.get((payload, where, backend, "cobsp_api"))
                if raw is None or api is None:
                    continue
                print(f"| {where.replace('_', ' ')} | {backend} | {raw:.1f} | "
                      f"{api:.1f} | {api / raw:.2f} |" + (f" {api / 2:.1f} |" if hop else ""))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
