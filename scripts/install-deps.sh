#!/usr/bin/env bash
# Installs semmap's build and test dependencies from Debian 12 packages.
# Idempotent and fast when everything is already there: it only calls apt
# when a package is missing. Run as root (or with sudo).
set -euo pipefail

packages=(
  cmake ninja-build g++ pkg-config git ca-certificates
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler grpc-proto
  libopencv-dev libeigen3-dev liboctomap-dev libspdlog-dev libfmt-dev
  libgtest-dev libgmock-dev libbenchmark-dev libhwy-dev libcpp-httplib-dev nlohmann-json3-dev
  libzstd-dev libssl-dev openssl
  python3 python3-grpcio python3-grpc-tools
  # The fuzz targets' tree (scripts/fuzz.sh, docs/security.md): clang 14
  # with libFuzzer and the sanitizer runtimes.
  clang-14 libclang-rt-14-dev
  # The cluster (scripts/cluster.sh, tests/cluster, docs/operations.md):
  # the proxy in front of the replicas and etcd for session ownership;
  # python3-yaml for the deployment files' consistency test.
  haproxy etcd-server python3-yaml
  # The interactive annotation window's test: a virtual X server, real X
  # input events and a screenshot (semmap-annotate-gui, docs/annotation.md).
  xvfb xauth xdotool x11-apps
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; fi
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
