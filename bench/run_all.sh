#!/usr/bin/env bash
# Regenerates bench/results/*.json: the raw Google Benchmark output behind
# every table of docs/performance.md. Run on a quiet machine, one benchmark
# binary at a time (each table's ratios come from one run).
# usage: bench/run_all.sh [BUILD_DIR] [NAME...]   (default build/release, all;
# `wire` and `transport_veth` only when named: they need root)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
shift || true
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(estimation planning message transport team scenario_full)
mkdir -p bench/results
for name in "${names[@]}"; do
  if [ "$name" = wire ]; then
    # Bytes on the wire (needs root: network namespaces): the E5 team of
    # tests/network/netns_team_test.cpp, live (on the sensor clock, as a team
    # flies: discovery's share is per second, data per keyframe), across
    # three namespaces, clean and
    # at 20% loss, mixed vendors and Fast DDS alone; `cobsp wire` on the
    # bridge-port captures, per robot-keyframe (2 robots x 26 keyframes),
    # and the steady state: from 10 s after the first datagram to the end.
    run=(sim/scenarios/e5_expendable_vs_bsp_mr.json --variant dark_corridor
         --plan Expendable-MR --runs 1 --duration 25 --replan 10 --live)
    for c in "clean mixed" "loss20 mixed --loss 20" "clean fastdds" "clean cyclone"; do
      set -- $c
      tag=$1 backend=$2; shift 2
      dir=$(mktemp -d)
      echo "run_all.sh: wire $tag $backend" >&2
      deploy/netns-team.sh --out-dir "$dir/net" "$@" -- "$build/tools/cobsp" run --backend \
        "$backend" --domain 60 "${run[@]}" --out "$dir/run" >/dev/null
      "$build/tools/cobsp" wire "$dir"/net/link_h*.pcap --per 52 --steady-after 10 \
        > "bench/results/wire_${tag}_${backend}.json"
      rm -rf "$dir"
    done
    continue
  fi
  if [ "$name" = transport_veth ]; then
    # The cross-process round trips with the pong process on another
    # network namespace, over a veth link and a bridge (deploy/netns-team.sh,
    # private /dev/shm per host: no shared memory), unicast peers.
    echo "run_all.sh: transport_veth" >&2
    deploy/netns-team.sh --hosts 2 --exec -- "$PWD/$build/bench/cobsp_transport_bench" \
      --pong-via @on-h2 --team-hosts @team-hosts \
      --benchmark_out="$PWD/bench/results/transport_veth.json" --benchmark_out_format=json
    continue
  fi
  if [ "$name" = scenario_full ]; then
    # The keyframe-by-keyframe tables: cobsp-reference's JSON on the
    # 1000-keyframe scenario, incremental (the default) and batch.
    ref=../shared/reference/gtsam/scenario_full
    echo "run_all.sh: scenario_full" >&2
    "$build/tools/cobsp-reference" "$ref" > bench/results/scenario_full_incremental.json
    "$build/tools/cobsp-reference" "$ref" --batch > bench/results/scenario_full_batch.json
    continue
  fi
  bin="$build/bench/cobsp_${name}_bench"
  [ -x "$bin" ] || { echo "run_all.sh: $bin is not built" >&2; exit 1; }
  # Planning and team benchmarks fix their own iterations (seconds each); the others
  # are repeated for medians.
  reps=()
  [ "$name" = planning ] || [ "$name" = team ] ||
    reps=(--benchmark_repetitions=5 --benchmark_report_aggregates_only=true)
  echo "run_all.sh: $name" >&2
  "$bin" "${reps[@]}" --benchmark_out="bench/results/${name}.json" --benchmark_out_format=json
done
