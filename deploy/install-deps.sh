#!/usr/bin/env bash
# Installs the Debian 12 packages cobsp builds and tests with. Idempotent:
# packages already present are left alone, and nothing else is changed.
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake ninja-build pkg-config
  # DDS: Fast DDS 2.9 (C++) and Cyclone DDS 0.10 (C), their IDL compilers
  # and tools (fastdds shm clean, ddsperf)
  libfastrtps-dev fastddsgen fastdds-tools cyclonedds-dev cyclonedds-tools
  # math: Eigen, CHOLMOD (SuiteSparse); JSON for reference data and results
  libeigen3-dev libsuitesparse-dev nlohmann-json3-dev
  # planning: OMPL (PRM roadmaps)
  libompl-dev
  # tests and benchmarks
  libgtest-dev libbenchmark-dev
  # network tests: namespaces and veth (ip), packet capture (tcpdump),
  # packet loss and partitions inside a namespace (nft; the kernel has no netem)
  iproute2 tcpdump nftables
  # analysis scripts behind docs tables (bench/report.py, tools/bracket_widths.py)
  python3
)

if [ "$(id -u)" != 0 ]; then
  echo "install-deps.sh: must run as root (it calls apt-get); try: sudo $0" >&2
  exit 1
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps.sh: all ${#packages[@]} packages already installed"
  exit 0
fi

echo "install-deps.sh: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps.sh: done"
