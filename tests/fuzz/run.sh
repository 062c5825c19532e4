#!/usr/bin/env bash
# Runs one fuzz target for a while on a corpus seeded from models/ and the
# shared benchmarks: tests/fuzz/run.sh TARGET SECONDS [BUILD_DIR]
#   TARGET: kvp | pddl | pks | scene | http_body | urdf | dds
# The corpus grows in BUILD_DIR/fuzz-corpus/TARGET (kept between runs);
# crashes, leaks and timeouts land in BUILD_DIR/fuzz-findings/TARGET.
set -euo pipefail
target=$1
seconds=$2
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build=${3:-$root/build/fuzz}
shared=${KVP_SHARED_DIR:-$root/../shared}
bin="$build/bin/fuzz_$target"
[[ -x "$bin" ]] || { echo "run.sh: $bin is missing: cmake --preset fuzz && cmake --build --preset fuzz" >&2; exit 2; }
corpus="$build/fuzz-corpus/$target"
findings="$build/fuzz-findings/$target"
mkdir -p "$corpus" "$findings"

# Seeds: "domain\n%%\nproblem" for the two-text targets, files as they are
# for the others, a route line and a body for http_body.
seed() { cp "$1" "$corpus/seed-$(basename "$(dirname "$1")")-$(basename "$1")"; }
pair() { { cat "$1"; printf '\n%%%%\n'; cat "$2"; } > "$corpus/seed-$(basename "$(dirname "$1")")-$(basename "$2")"; }
case $target in
  kvp)
    for d in "$root"/models/domains/*/domain.kvp "$root"/models/bartender/domain.kvp; do
      seed "$d"
      for p in "$(dirname "$d")"/p*.kvp; do [[ -e "$p" ]] && pair "$d" "$p"; done
    done ;;
  pddl)
    for d in $(find "$shared/benchmarks" -name domain.pddl | sort | head -60); do
      p=$(find "$(dirname "$d")" -name '*.pddl' ! -name domain.pddl | sort | head -1)
      [[ -n "$p" ]] && pair "$d" "$p" || seed "$d"
    done ;;
  pks)
    for f in "$shared"/benchmarks/pks/*.xml "$root"/models/domains/*/*.xml; do [[ -e "$f" ]] && seed "$f"; done ;;
  scene)
    seed "$root/models/bartender/scene.json" ;;
  http_body)
    printf 'POST /v1/plan\n{"domain": "bartender-symbolic", "problem": "problem p for bartender\\n"}' > "$corpus/seed-plan-name"
    { printf 'POST /v1/plan\n'; python3 -c 'import json,sys; print(json.dumps({"domain": open(sys.argv[1]).read(), "problem": open(sys.argv[2]).read(), "limits": {"max_nodes": 100}}))' \
        "$root/models/domains/lights/domain.kvp" "$root/models/domains/lights/p01.kvp"; } > "$corpus/seed-plan-text"
    { printf 'PUT /v1/scene\n'; cat "$root/models/bartender/scene.json"; } > "$corpus/seed-scene"
    printf 'POST /v1/scene/objects\n{"name": "b9", "type": "bottle", "at": "left"}' > "$corpus/seed-object"
    printf 'PATCH /v1/scene/objects/b9\n{"pose": {"position": [0.5, 0, 0.8]}}' > "$corpus/seed-patch"
    printf 'POST /v1/check\n{"kind": "reachable", "location": "left", "manipulator": "robotleft"}' > "$corpus/seed-check" ;;
  urdf)
    # The shared robots' relative mesh paths as package:// URIs (fuzz_urdf
    # resolves packages against ../shared/models; relative paths against
    # models/bartender, where arm.urdf's meshes are).
    seed "$root/models/bartender/arm.urdf"
    for f in "$shared"/models/ur5/ur5_robot.urdf "$shared"/models/yumi/yumi.urdf; do
      [[ -e "$f" ]] || continue
      package=$(basename "$(dirname "$f")")
      sed "s#filename=\"meshes/#filename=\"package://$package/meshes/#g" "$f" > "$corpus/seed-$package-$(basename "$f")"
    done ;;
  dds)
    # Bytes for FuzzedDataProvider: no text to start from, a few fixed
    # pseudo-random inputs of growing length.
    python3 -c 'import random,sys
for n in range(8):
    random.seed(n)
    open(sys.argv[1] + "/seed-random-%d" % n, "wb").write(bytes(random.randrange(256) for _ in range(64 << n)))' "$corpus" ;;
  *) echo "run.sh: unknown target '$target'" >&2; exit 2 ;;
esac

echo "fuzz_$target: $(ls "$corpus" | wc -l) inputs in the corpus, $seconds s"
cd "$findings"
exec "$bin" "$corpus" -max_total_time="$seconds" -max_len=65536 -timeout=10 -rss_limit_mb=4096 \
  -print_final_stats=1 -artifact_prefix="$findings/"
