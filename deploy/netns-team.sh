#!/usr/bin/env bash
# A cobsp team across network namespaces as hosts, on one machine:
#
#   deploy/netns-team.sh [--hosts N] [--place NODE=HOST]... [--loss PCT]
#                        [--partition HOST@KEYFRAME:SECONDS] [--out-dir DIR]
#                        -- COBSP run FILE --plan METHOD [run options]
#   deploy/netns-team.sh --attach TOOLDIR --place NODE=HOST... [same options]
#                        -- FILE SERVICE-ARGS...
#
#   deploy/netns-team.sh --exec [--hosts N] [same options] -- COMMAND...
#
# The third form runs any COMMAND on host 1, its arguments "@on-hN"
# replaced by a command that runs its own arguments on host N, and
# "@team-hosts" by the host list (the transport hop over the link:
# bench/run_all.sh transport_veth).
#
# The second form is a team of units: every service started on its host as
# its own command with the same SERVICE-ARGS (services/service_main.hpp;
# what deploy/systemd/team.env holds), cobsp-sensors on host 1 writing the
# run into DIR/sensors, the services stopped (SIGTERM) after it and their
# exit codes checked.
#
# Makes N hosts (namespaces cobsp-h1-PID .. cobsp-hN-PID, default 3) on a
# bridge in a namespace of its own (198.18.0.0/24, the RFC 2544 benchmarking
# range, never routed; no link to this machine's network), each with a
# private /dev/shm so that shared memory cannot bypass the link. The runner
# (`cobsp run`: the sensor simulator and the recorder) runs on host 1; every
# service is a process on the host --place gives it (NODE: a robot id or
# "planner"; default: robot r on host 2 + (r-1) mod (N-1), the planner on
# host N), started through `--launch`, all with `--team-hosts` (the
# unicast-peer scope: no multicast, MTU-sized datagrams).
#
#   --loss PCT            every host drops PCT % of the packets arriving on
#                         its link (nftables: this kernel has no netem)
#   --partition H@K:S     once the run reports keyframe K, host H drops all
#                         traffic on its link for S seconds; fails if the run
#                         was over before the partition was
#   --out-dir DIR         keeps DIR/run.log (the runner's stderr: progress and
#                         the transport counters), DIR/link_hN.pcap (every
#                         RTPS datagram host N sent on its link; `cobsp wire`
#                         splits them by topic and purpose) and
#                         DIR/report.json (RTPS
#                         datagrams per host pair, RTPS datagrams seen outside
#                         the namespaces, the largest RTPS datagram, the
#                         packets the loss rules dropped, the partition's
#                         times)
#
# The command's stdout is this script's stdout; its exit code is the
# command's (or 1 when the set-up or a check failed). Needs root, ip,
# unshare, nft (for --loss/--partition) and tcpdump (for the capture);
# everything it creates is removed on exit.
set -u

hosts=3; loss=0; partition=""; out_dir=""; attach=""; exec_mode=false
declare -A place=()
while [ $# -gt 0 ]; do
  case "$1" in
    --hosts) hosts=$2; shift 2 ;;
    --place) place[${2%%=*}]=${2#*=}; shift 2 ;;
    --loss) loss=$2; shift 2 ;;
    --partition) partition=$2; shift 2 ;;
    --out-dir) out_dir=$2; shift 2 ;;
    --attach) attach=$2; shift 2 ;;
    --exec) exec_mode=true; shift ;;
    --) shift; break ;;
    *) echo "netns-team.sh: unknown option '$1' (see the header of $0)" >&2; exit 2 ;;
  esac
done
if [ $# -lt 1 ] || { [ "$exec_mode" = false ] && [ $# -lt 2 ]; }; then
  echo "netns-team.sh: give -- COBSP run FILE ... (or --attach DIR -- FILE ..., or --exec -- COMMAND ...)" >&2
  exit 2
fi
if [ "$exec_mode" = true ] && { [ -n "$attach" ] || [ ${#place[@]} != 0 ]; }; then
  echo "netns-team.sh: --exec takes neither --attach nor --place" >&2; exit 2
fi
if [ -n "$attach" ] && [ ${#place[@]} = 0 ]; then
  echo "netns-team.sh: --attach needs --place NODE=HOST for every service" >&2; exit 2
fi
if [ "$(id -u)" != 0 ]; then echo "netns-team.sh: needs root (network namespaces)" >&2; exit 77; fi
for tool in ip unshare; do
  command -v $tool >/dev/null || { echo "netns-team.sh: $tool is not installed" >&2; exit 77; }
done
if [ "$loss" != 0 ] || [ -n "$partition" ]; then
  command -v nft >/dev/null || { echo "netns-team.sh: nft is not installed (nftables)" >&2; exit 77; }
fi
if ! [[ "$hosts" =~ ^[0-9]+$ ]] || [ "$hosts" -lt 2 ] || [ "$hosts" -gt 8 ]; then
  echo "netns-team.sh: --hosts must be 2..8" >&2; exit 2
fi

tag=$$
bridge_ns="cobsp-br-$tag"
work=$(mktemp -d)
[ -n "$out_dir" ] || out_dir="$work/out"
mkdir -p "$out_dir"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done
  wait 2>/dev/null
  for h in $(seq 1 "$hosts"); do ip netns del "cobsp-h$h-$tag" 2>/dev/null; done
  ip netns del "$bridge_ns" 2>/dev/null
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "netns-team.sh: $*" >&2; exit 1; }

address() { echo "198.18.0.$1"; }
ns_of() { echo "cobsp-h$1-$tag"; }

# The link: a bridge in its own namespace, one veth per host.
ip netns add "$bridge_ns" || fail "cannot create namespace $bridge_ns"
ip -n "$bridge_ns" link add br0 type bridge || fail "cannot create the bridge"
ip -n "$bridge_ns" link set br0 up
team_hosts=""
for h in $(seq 1 "$hosts"); do
  ns=$(ns_of "$h")
  ip netns add "$ns" || fail "cannot create namespace $ns"
  ip link add "cbh$h-$tag" type veth peer name "cbb$h-$tag" || fail "cannot create a veth pair"
  ip link set "cbh$h-$tag" netns "$ns"
  ip link set "cbb$h-$tag" netns "$bridge_ns"
  ip -n "$ns" link set "cbh$h-$tag" name eth0
  ip -n "$ns" addr add "$(address "$h")/24" dev eth0
  ip -n "$ns" link set lo up
  ip -n "$ns" link set eth0 up
  ip -n "$bridge_ns" link set "cbb$h-$tag" master br0
  ip -n "$bridge_ns" link set "cbb$h-$tag" up
  team_hosts="$team_hosts${team_hosts:+,}$(address "$h")"
  # on-hN COMMAND...: runs COMMAND on host N with a private /dev/shm; every
  # step execs, so the command keeps the pid the runner started.
  cat >"$work/on-h$h" <<EOF
#!/bin/sh
exec ip netns exec $ns unshare --mount --propagation private \
  sh -c 'mount -t tmpfs -o size=256m cobsp-shm /dev/shm && exec "\$0" "\$@"' "\$@"
EOF
  chmod +x "$work/on-h$h"
  if [ "$loss" != 0 ]; then
    ip netns exec "$ns" nft -f - <<EOF || fail "cannot add the loss rule on host $h"
table inet cobsp_loss {
  chain input {
    type filter hook input priority 0;
    iifname "eth0" numgen random mod 100 < $loss counter drop
  }
}
EOF
  fi
done

# Where the services run.
launch=()
for r in "${!place[@]}"; do
  [ "${place[$r]}" -ge 1 ] && [ "${place[$r]}" -le "$hosts" ] 2>/dev/null ||
    fail "--place $r=${place[$r]}: no such host"
  launch+=(--launch "$r=$work/on-h${place[$r]}")
done
if [ ${#place[@]} = 0 ]; then
  # Robots 1..8 (ids the scenario does not have are never started).
  for r in $(seq 1 8); do launch+=(--launch "$r=$work/on-h$((2 + (r - 1) % (hosts - 1)))"); done
  launch+=(--launch "planner=$work/on-h$hosts")
fi

# Captures: the bridge (every datagram between hosts) and this machine's own
# interfaces (RTPS leaving the namespaces would show there; loopback aside,
# where other cobsp tests may run).
# Each host's bridge port, frames coming from the host only (-Q in): every
# datagram between hosts is in exactly one file.
rtps='udp and udp[8:4] = 0x52545053'
captures=()
if command -v tcpdump >/dev/null; then
  for h in $(seq 1 "$hosts"); do
    ip netns exec "$bridge_ns" tcpdump -i "cbb$h-$tag" -Q in -n -U -w "$out_dir/link_h$h.pcap" \
      "$rtps" 2>/dev/null &
    captures+=($!); pids+=($!)
  done
  tcpdump -i any -n -U -w "$work/outside.pcap" "$rtps and not net 127.0.0.0/8" 2>/dev/null &
  captures+=($!); pids+=($!)
  sleep 1
fi

# The run.
start=$(date +%s.%N)
services=()
if [ -n "$attach" ]; then
  for node in "${!place[@]}"; do
    if [ "$node" = planner ]; then
      cmd=("$attach/cobsp-planner" "$@")
    else
      cmd=("$attach/cobsp-estimator" "$@" --robot "$node")
    fi
    "$work/on-h${place[$node]}" "${cmd[@]}" --team-hosts "$team_hosts" \
      2>"$out_dir/service_$node.log" &
    services+=($!); pids+=($!)
  done
  "$work/on-h1" "$attach/cobsp-sensors" "$@" --team-hosts "$team_hosts" \
    --out "$out_dir/sensors" 2>"$out_dir/run.log" &
elif [ "$exec_mode" = true ]; then
  args=()
  for a in "$@"; do
    case "$a" in
      @team-hosts) args+=("$team_hosts") ;;
      @on-h[0-9]*)
        h=${a#@on-h}
        [ -x "$work/on-h$h" ] || fail "$a: no such host"
        args+=("$work/on-h$h") ;;
      *) args+=("$a") ;;
    esac
  done
  "$work/on-h1" "${args[@]}" 2> >(tee "$out_dir/run.log" >&2) &
else
  "$work/on-h1" "$@" --processes --team-hosts "$team_hosts" "${launch[@]}" 2>"$out_dir/run.log" &
fi
run=$!; pids+=($run)

partition_json="null"
if [ -n "$partition" ]; then
  p_host=${partition%%@*}; rest=${partition#*@}; p_keyframe=${rest%%:*}; p_seconds=${rest#*:}
  [ "$p_host" -ge 1 ] && [ "$p_host" -le "$hosts" ] 2>/dev/null || fail "--partition: no host $p_host"
  # Wait for the run's progress to pass the keyframe.
  while kill -0 "$run" 2>/dev/null; do
    seen=$(tr '\r' '\n' <"$out_dir/run.log" | sed -n 's/.*keyframe \([0-9]*\) of.*/\1/p' | tail -1)
    [ -n "$seen" ] && [ "$seen" -ge "$p_keyframe" ] && break
    sleep 0.2
  done
  kill -0 "$run" 2>/dev/null || fail "the run ended before keyframe $p_keyframe: no partition"
  p_start=$(date +%s.%N)
  ip netns exec "$(ns_of "$p_host")" nft -f - <<EOF || fail "cannot add the partition rule"
table inet cobsp_partition {
  chain input { type filter hook input priority 0; iifname "eth0" drop; }
  chain output { type filter hook output priority 0; oifname "eth0" drop; }
}
EOF
  echo "netns-team.sh: host $p_host cut off at keyframe $seen for $p_seconds s" >&2
  sleep "$p_seconds"
  ip netns exec "$(ns_of "$p_host")" nft delete table inet cobsp_partition
  p_end=$(date +%s.%N)
  alive=false; kill -0 "$run" 2>/dev/null && alive=true
  echo "netns-team.sh: host $p_host back after $p_seconds s (run still going: $alive)" >&2
  partition_json=$(awk -v h="$p_host" -v k="$seen" -v t0="$start" -v a="$p_start" -v b="$p_end" \
    -v alive="$alive" 'BEGIN { printf "{\"host\": %d, \"keyframe\": %d, \"start_s\": %.3f, \"end_s\": %.3f, \"run_alive_at_end\": %s}", h, k, a - t0, b - t0, alive }')
  [ "$alive" = true ] || { wait "$run"; fail "the run was over before the partition ended"; }
fi
wait "$run"; code=$?
# Units: each service stops on SIGTERM with exit code 0.
for p in "${services[@]}"; do
  kill -TERM "$p" 2>/dev/null
  wait "$p"; service_code=$?
  if [ "$service_code" != 0 ]; then
    echo "netns-team.sh: a service exited with code $service_code (logs in $out_dir)" >&2
    [ "$code" != 0 ] || code=1
  fi
done

# Packets the loss rules dropped, over all hosts.
dropped=0
if [ "$loss" != 0 ]; then
  for h in $(seq 1 "$hosts"); do
    n=$(ip netns exec "$(ns_of "$h")" nft list table inet cobsp_loss |
      sed -n 's/.*counter packets \([0-9]*\).*/\1/p')
    dropped=$((dropped + ${n:-0}))
  done
fi

pairs="{}"; outside_count=null; largest=null
if [ ${#captures[@]} != 0 ]; then
  sleep 1
  kill -INT "${captures[@]}" 2>/dev/null; wait "${captures[@]}" 2>/dev/null
  pairs=$(for f in "$out_dir"/link_h*.pcap; do tcpdump -r "$f" -n 2>/dev/null; done |
    sed -n 's/.* IP \([0-9.]*\)\.[0-9]* > \([0-9.]*\)\.[0-9]*:.*/\1>\2/p' | sort | uniq -c |
    awk 'BEGIN { printf "{" } { printf "%s\"%s\": %d", (NR > 1 ? ", " : ""), $2, $1 } END { printf "}" }')
  outside_count=$(tcpdump -r "$work/outside.pcap" -n 2>/dev/null | wc -l)
  largest=$(for f in "$out_dir"/link_h*.pcap; do tcpdump -r "$f" -n 2>/dev/null; done |
    sed -n 's/.*UDP, length \([0-9]*\).*/\1/p' | sort -n | tail -1)
  largest=${largest:-0}
fi
cat >"$out_dir/report.json" <<EOF
{"hosts": $hosts, "team_hosts": "$team_hosts", "loss_percent": $loss, "exit_code": $code,
 "packets_dropped": $dropped, "largest_rtps_datagram_bytes": $largest,
 "rtps_datagrams_between": $pairs, "rtps_datagrams_outside": $outside_count,
 "partition": $partition_json}
EOF
exit $code
