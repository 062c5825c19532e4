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
  libcpp-httplib-dev libssl-dev openssl libfastrtps-dev libfastcdr-dev fastddsgen libsqlite3-dev libpqxx-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev libfcl-dev libccd-dev
  cyclonedds-dev cyclonedds-tools wrk python3-jsonschema
  # the PostgreSQL store's and the cluster's tests start their own servers
  # (initdb, pg_ctl; nginx in front of the replicas); the deployment check
  # runs haproxy -c and reads the Kubernetes manifests with PyYAML
  postgresql nginx haproxy python3-yaml
  # the npm tools below (OpenAPI validator, three.js, puppeteer-core), and
  # the browser of the viewer's tests
  npm chromium
)
# --fuzz: also clang and libFuzzer, for the fuzz preset (tests/fuzz/README.md).
if [ "${1:-}" = "--fuzz" ]; then packages+=(clang libclang-rt-14-dev); fi

# Tools from the npm registry, into build/tools/npm (project-local, never
# global), pinned to versions that run on Debian 12's Node 18:
#   @redocly/cli     the OpenAPI validator (tests/service: service.openapi_lint);
#                    the 2.x line needs Node 20.19 or later
#   three            the viewer's 3D view (ui/, copied into share/kvp/ui/vendor)
#   puppeteer-core   the viewer's browser tests (tests/ui), driving Debian's
#                    chromium; 25 and later need Node 22
npm_tools=("@redocly/cli@1.34.5" "three@0.187.0" "puppeteer-core@24.43.1")
install_npm_tools() {
  local root prefix tool name version wanted=()
  root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
  prefix="$root/build/tools/npm"
  for tool in "${npm_tools[@]}"; do
    name="${tool%@*}"
    version="${tool##*@}"
    if ! grep -q "\"version\": \"$version\"" "$prefix/node_modules/$name/package.json" 2>/dev/null; then
      wanted+=("$tool")
    fi
  done
  if [ ${#wanted[@]} -eq 0 ]; then
    echo "setup: ${npm_tools[*]} already in $prefix"
    return
  fi
  echo "setup: installing ${wanted[*]} into $prefix"
  mkdir -p "$prefix"
  npm install --prefix "$prefix" --no-audit --no-fund --loglevel=error "${npm_tools[@]}" >/dev/null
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
