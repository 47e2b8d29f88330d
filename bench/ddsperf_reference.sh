#!/usr/bin/env bash
# Cyclone's own ping-pong (ddsperf) across processes with cobsp's localhost
# configuration, 2 KB payload: the vendor reference quoted in
# docs/performance.md. Prints ddsperf's last latency line (50% = median).
set -euo pipefail
domain=${1:-33}
export CYCLONEDDS_URI="file://$(cd "$(dirname "$0")/.." && pwd)/deploy/dds/cyclonedds-localhost.xml"
ddsperf -i "$domain" pong >/dev/null 2>&1 &
pong=$!
trap 'kill $pong 2>/dev/null' EXIT
sleep 0.5
ddsperf -i "$domain" -D 6 ping size 2k 2>&1 | grep ' size 2048 ' | tail -1
