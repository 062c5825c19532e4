#!/usr/bin/env bash
# Installs every Debian package KVP's build, tests and benchmarks need.
# Non-interactive and idempotent: when everything is present it installs
# nothing and says so. Run as root (or with sudo available). With --fuzz, also
# what the libFuzzer targets need (clang, libclang-rt-14-dev).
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
  libcpp-httplib-dev libssl-dev libfastrtps-dev libfastcdr-dev fastddsgen libsqlite3-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev libfcl-dev libccd-dev
  cyclonedds-dev cyclonedds-tools wrk python3-jsonschema
  # the OpenAPI validator of the service tests (installed below with npm)
  npm
)
# --fuzz: also clang and libFuzzer, for the fuzz preset (tests/fuzz/README.md).
if [ "${1:-}" = "--fuzz" ]; then packages+=(clang libclang-rt-14-dev); fi

# The OpenAPI validator (tests/service: service.openapi_lint), from the npm
# registry into build/tools/npm (project-local, never global). 1.34 runs on
# Debian 12's Node 18; the 2.x line needs Node 20.19 or later.
redocly_version=1.34.5
install_npm_tools() {
  local root prefix
  root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
  prefix="$root/build/tools/npm"
  if [ -x "$prefix/node_modules/.bin/redocly" ] &&
    grep -q "\"version\": \"$redocly_version\"" "$prefix/node_modules/@redocly/cli/package.json" 2>/dev/null; then
    echo "setup: @redocly/cli $redocly_version already in $prefix"
    return
  fi
  echo "setup: installing @redocly/cli $redocly_version into $prefix"
  mkdir -p "$prefix"
  npm install --prefix "$prefix" --no-audit --no-fund --loglevel=error "@redocly/cli@$redocly_version" >/dev/null
}

missing=()
for p in "${packages[@]}"; do
  # A Node.js from elsewhere (e.g. NodeSource) brings its own npm, which the
  # Debian npm package would conflict with.
  if [ "$p" = npm ] && command -v npm >/dev/null 2>&1; then continue; fi
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages already installed; nothing to do"
  install_npm_tools
  exit 0
fi

sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi

echo "setup: installing ${#missing[@]} missing package(s): ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
install_npm_tools
echo "setup: done"
