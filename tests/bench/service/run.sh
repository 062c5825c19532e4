#!/usr/bin/env bash
# The service benchmark (not run by ctest): starts kvp-server on a free port
# with the bartender scene, warms it, and measures with wrk on loopback
#   1. GET /v1/health
#   2. POST /v1/plan on the warm bartender scene ("problem": "scene", dfs)
#   3. POST /v1/plan with domain and problem text (bartender p02, extern-table)
# and prints requests per second and p50/p99 latency for each.
#
# Usage: run.sh KVP_SERVER_BINARY [DURATION_S] [REPO_ROOT]
set -euo pipefail
server=${1:?usage: run.sh KVP_SERVER_BINARY [DURATION_S] [REPO_ROOT]}
duration=${2:-10}
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root=${3:-"$(cd "$here/../../.." && pwd)"}
command -v wrk >/dev/null || { echo "run.sh: wrk is not installed (deploy/setup.sh)"; exit 1; }

work=$(mktemp -d)
trap 'kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; rm -rf "$work"' EXIT
"$server" --listen 127.0.0.1:0 --port-file "$work/port" --model-root "$root/models" \
  --scene "$root/models/bartender/scene.json" --cache-folder "$work/cache" --store "sqlite:$work/kvp.db" \
  --threads 40 --plan-threads 2 --log-level warn 2>"$work/server.log" &
pid=$!
for _ in $(seq 1 200); do [ -s "$work/port" ] && break; sleep 0.05; done
url="http://127.0.0.1:$(cat "$work/port")"
for _ in $(seq 1 600); do curl -sf "$url/v1/ready" >/dev/null && break; sleep 0.1; done
curl -sf "$url/v1/ready" >/dev/null || { echo "run.sh: the server is not ready"; cat "$work/server.log"; exit 1; }

# The scene's domain (KVP_BENCH_SCENE_DOMAIN: a name or path, default the
# geometric bartender domain beside the scene).
scene_body="{\"domain\":\"${KVP_BENCH_SCENE_DOMAIN:-bartender}\",\"problem\":\"scene\",\"search\":\"dfs\"}"
text_body=$(python3 -c 'import json,sys; print(json.dumps({"domain":"bartender-symbolic","problem":open(sys.argv[1]).read(),"search":"dfs"}))' \
  "$root/models/domains/bartender-symbolic/p02.kvp")
# Warm the extern cache of the scene session.
for _ in 1 2 3; do curl -sf -XPOST "$url/v1/plan" -d "$scene_body" -o /dev/null; done
status=$(curl -sf -XPOST "$url/v1/plan" -d "$scene_body" | python3 -c 'import json,sys; print(json.load(sys.stdin)["status"])')
[ "$status" = solved ] || { echo "run.sh: the scene plan is '$status', not solved"; exit 1; }

# wrk prints "Requests/sec: N" and, with --latency, "50%  1.23ms" ... "99%  4.56ms".
measure() {  # name connections [script body]
  local name=$1 conns=$2 out
  if [ $# -gt 2 ]; then
    out=$(KVP_BENCH_BODY="$4" wrk -t2 -c"$conns" -d"${duration}s" --latency -s "$3" "$url/v1/plan")
  else
    out=$(wrk -t2 -c"$conns" -d"${duration}s" --latency "$url/v1/health")
  fi
  local rps p50 p99 non2xx
  rps=$(awk '/Requests\/sec/ {print $2}' <<<"$out")
  p50=$(awk '$1 == "50%" {print $2}' <<<"$out")
  p99=$(awk '$1 == "99%" {print $2}' <<<"$out")
  non2xx=$(awk '/Non-2xx/ {print $NF}' <<<"$out")
  printf "%-34s %5s %12s %10s %10s %8s\n" "$name" "$conns" "$rps" "$p50" "$p99" "${non2xx:-0}"
}

echo "kvp-server $("$server" --version | awk '{print $2}'), $(nproc) cores, ${duration} s per row, wrk -t2"
printf "%-34s %5s %12s %10s %10s %8s\n" "request" "conns" "req/s" "p50" "p99" "non-2xx"
measure "GET /v1/health" 32
measure "POST /v1/plan scene (warm, dfs)" 2 "$here/plan.lua" "$scene_body"
measure "POST /v1/plan scene (warm, dfs)" 8 "$here/plan.lua" "$scene_body"
measure "POST /v1/plan text p02 (dfs)" 8 "$here/plan.lua" "$text_body"
