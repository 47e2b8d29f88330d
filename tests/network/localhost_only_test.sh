#!/usr/bin/env bash
# The default (localhost) scope sends no RTPS datagram off the loopback
# interface: a capture on every other interface during a cross-vendor
# exchange must count zero. Needs root and tcpdump; exit 77 (skip) otherwise.
set -u
peer=$1
if [ "$(id -u)" != 0 ]; then echo "SKIP: needs root to capture packets"; exit 77; fi
if ! command -v tcpdump >/dev/null; then echo "SKIP: tcpdump is not installed"; exit 77; fi

work=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null; wait 2>/dev/null; rm -rf "$work"' EXIT
# RTPS datagrams (payload starts with "RTPS") not between loopback addresses.
filter='udp and not (src net 127.0.0.0/8 and dst net 127.0.0.0/8) and udp[8:4] = 0x52545053'
tcpdump -i any -n -w "$work/capture.pcap" "$filter" 2>"$work/tcpdump.log" &
tcpdump_pid=$!
sleep 1

status=0
for writer in fastdds cyclonedds; do
  for reader in fastdds cyclonedds; do
    prefix="cobsp_localhost_$$_${writer}_${reader}"
    "$peer" --role writer --mode exchange --backend "$writer" --domain 24 --prefix "$prefix" >/dev/null &
    wpid=$!
    if ! "$peer" --role reader --mode exchange --backend "$reader" --domain 24 --prefix "$prefix" >"$work/reader.log"; then
      echo "FAIL: exchange $writer -> $reader did not complete"; cat "$work/reader.log"; status=1
    fi
    kill "$wpid" 2>/dev/null; wait "$wpid" 2>/dev/null
  done
done
sleep 1
kill -INT "$tcpdump_pid"; wait "$tcpdump_pid" 2>/dev/null
count=$(tcpdump -r "$work/capture.pcap" -n 2>/dev/null | wc -l)
echo "RTPS datagrams seen off loopback during 4 exchanges: $count"
if [ "$count" != 0 ]; then
  tcpdump -r "$work/capture.pcap" -n 2>/dev/null | head -10
  status=1
fi
[ $status = 0 ] && echo "1 passed, 0 failed" || echo "0 passed, 1 failed"
exit $status
