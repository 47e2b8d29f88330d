#!/usr/bin/env bash
# Installs the Debian 12 packages cobsp builds and tests with. Idempotent:
# packages already present are left alone. One system setting is kept: the
# libblas.so.3 / liblapack.so.3 alternatives stay on the reference BLAS
# that CHOLMOD was tested with (installing OpenBLAS would switch them; the
# planner loads OpenBLAS by its own name instead). An alternative set by
# hand (manual mode) is left as it is.
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake ninja-build pkg-config
  # DDS: Fast DDS 2.9 (C++) and Cyclone DDS 0.10 (C), their IDL compilers
  # and tools (fastdds shm clean, ddsperf)
  libfastrtps-dev fastddsgen fastdds-tools cyclonedds-dev cyclonedds-tools
  # math: Eigen, CHOLMOD (SuiteSparse); JSON for reference data and results
  libeigen3-dev libsuitesparse-dev nlohmann-json3-dev
  # OpenBLAS, one thread: the planner's dense kernels measured on it
  # (graph/dense_kernels.hpp), loaded at run time, never linked
  libopenblas0-serial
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

# Keeps an alternative in auto mode on the reference library when that is
# installed.
keep_reference() {
  local name="$1" reference="$2"
  [ -e "$reference" ] || return 0
  update-alternatives --query "$name" 2>/dev/null | grep -q "^Status: auto" || return 0
  if [ "$(readlink -f "/etc/alternatives/$name")" != "$(readlink -f "$reference")" ]; then
    echo "install-deps.sh: $name kept on $reference (the reference BLAS CHOLMOD is tested with)"
    update-alternatives --quiet --set "$name" "$reference"
  fi
}

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps.sh: all ${#packages[@]} packages already installed"
else
  echo "install-deps.sh: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
lib=/usr/lib/x86_64-linux-gnu
keep_reference libblas.so.3-x86_64-linux-gnu "$lib/blas/libblas.so.3"
keep_reference liblapack.so.3-x86_64-linux-gnu "$lib/lapack/liblapack.so.3"
echo "install-deps.sh: done"
