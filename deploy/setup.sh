#!/usr/bin/env bash
# Installs every Debian package KVP's build, tests and benchmarks need.
# Non-interactive and idempotent: when everything is present it installs
# nothing and says so. Run as root (or with sudo available).
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake ninja-build ccache pkg-config git python3
  # engine
  libeigen3-dev libbullet-dev libbullet-extras-dev liburdfdom-dev
  libompl-dev libboost-filesystem-dev libboost-serialization-dev
  libopencv-dev libassimp-dev libspdlog-dev libcli11-dev libyaml-cpp-dev
  nlohmann-json3-dev
  # service and DDS
  libcpp-httplib-dev libssl-dev libfastrtps-dev libfastcdr-dev fastddsgen
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev libfcl-dev libccd-dev
  cyclonedds-dev cyclonedds-tools wrk python3-jsonschema
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages already installed; nothing to do"
  exit 0
fi

sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi

echo "setup: installing ${#missing[@]} missing package(s): ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup: done"
