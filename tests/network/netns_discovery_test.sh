#!/usr/bin/env bash
# Two hosts in network namespaces created here, joined by a veth pair
# (198.18.0.0/24, the RFC 2544 benchmarking range, never routed), each
# with the unicast-peer scope: a publisher in one discovers a subscriber in
# the other without any broker, on each vendor and across vendors. A capture
# on the link proves the samples crossed it. Needs root (exit 77 otherwise).
set -u
peer=$1
if [ "$(id -u)" != 0 ]; then echo "SKIP: needs root to create network namespaces"; exit 77; fi
if ! command -v ip >/dev/null; then echo "SKIP: iproute2 (ip) is not installed"; exit 77; fi

ns_a="cobsp-a-$$"; ns_b="cobsp-b-$$"; veth_a="cbA$$"; veth_b="cbB$$"
addr_a=198.18.0.1; addr_b=198.18.0.2
work=$(mktemp -d)
cleanup() {
  kill $(jobs -p) 2>/dev/null; wait 2>/dev/null
  ip netns del "$ns_a" 2>/dev/null; ip netns del "$ns_b" 2>/dev/null
  rm -rf "$work"
}
trap cleanup EXIT

ip netns add "$ns_a" && ip netns add "$ns_b" || { echo "FAIL: cannot create namespaces"; exit 1; }
ip link add "$veth_a" type veth peer name "$veth_b" || { echo "FAIL: cannot create veth"; exit 1; }
ip link set "$veth_a" netns "$ns_a"; ip link set "$veth_b" netns "$ns_b"
ip -n "$ns_a" addr add "$addr_a/24" dev "$veth_a"; ip -n "$ns_b" addr add "$addr_b/24" dev "$veth_b"
for ns in "$ns_a" "$ns_b"; do ip -n "$ns" link set lo up; done
ip -n "$ns_a" link set "$veth_a" up; ip -n "$ns_b" link set "$veth_b" up

capture=0
if command -v tcpdump >/dev/null; then
  ip netns exec "$ns_b" tcpdump -i "$veth_b" -n -w "$work/link.pcap" 'udp and udp[8:4] = 0x52545053' 2>/dev/null &
  capture=$!
  sleep 1
fi

passed=0; failed=0
for writer in fastdds cyclonedds; do
  for reader in fastdds cyclonedds; do
    prefix="cobsp_netns_$$_${writer}_${reader}"
    ip netns exec "$ns_a" "$peer" --role writer --mode exchange --backend "$writer" \
      --domain 25 --prefix "$prefix" --interface "$addr_a" --peer "$addr_b" >/dev/null &
    wpid=$!
    if ip netns exec "$ns_b" "$peer" --role reader --mode exchange --backend "$reader" \
         --domain 25 --prefix "$prefix" --interface "$addr_b" --peer "$addr_a" >"$work/reader.log"; then
      echo "ok: $writer in $ns_a -> $reader in $ns_b"; passed=$((passed + 1))
    else
      echo "FAIL: $writer in $ns_a -> $reader in $ns_b"; cat "$work/reader.log"; failed=$((failed + 1))
    fi
    kill "$wpid" 2>/dev/null; wait "$wpid" 2>/dev/null
  done
done

if [ "$capture" != 0 ]; then
  kill -INT "$capture"; wait "$capture" 2>/dev/null
  count=$(tcpdump -r "$work/link.pcap" -n 2>/dev/null | wc -l)
  echo "RTPS datagrams captured on the veth link: $count"
  if [ "$count" = 0 ]; then echo "FAIL: nothing crossed the link"; failed=$((failed + 1)); fi
fi
echo "$passed passed, $failed failed"
[ "$failed" = 0 ]
