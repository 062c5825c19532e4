#!/usr/bin/env bash
# The whole bartender demo (README, first command): kvp-server, kvp-fake-robot
# and kvp-vision as three processes on a private DDS domain; a plan on the
# server's scene requested over HTTP, executed on the fake robot over DDS
# (kvp-vision answers the sense requests from what it sees in an RGB-D frame
# rendered from the scene's camera, the bottles full or empty as the truth
# says: `kvp vision render`, docs/vision.md); prints the
# plan, the branch taken, the execution trace and the plan's timing (KVP
# paper, Table II). Exit 0 when the execution succeeded and exactly the empty
# bottles ended in the dishwasher; 1 otherwise.
#
# Needs only a release build (build/release/bin) and python3. Settings, all
# optional:
#   KVP_BIN=DIR           binaries (default: build/release/bin of this clone)
#   KVP_DEMO_DOMAIN=N     DDS domain id (default: random in 120..199)
#   KVP_DEMO_TRUTH=JSON   which bottles are empty, e.g. '{"bottle0": true, "bottle1": false, "bottle2": true}'
#   KVP_DEMO_SPEED=S      the execution runs S times faster than real time (default 10): the
#                         trajectories are commanded S times faster (POST /v1/execute speed) and
#                         the fake robot's gripper takes 0.2 / S s, so the arms-at-once timing holds
#   KVP_DEMO_KEEP=1       keep the work folder (logs, plan, trace) after the run
#   KVP_DEMO_VISION=V     rendered (default: kvp-vision on a rendered frame) or
#                         truth (kvp-fake-vision answers from the truth file)
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${KVP_BIN:-$root/build/release/bin}"
domain="${KVP_DEMO_DOMAIN:-$((120 + RANDOM % 80))}"
truth="${KVP_DEMO_TRUTH:-{\"bottle0\": true, \"bottle1\": false, \"bottle2\": true\}}"
speed="${KVP_DEMO_SPEED:-10}"
gripper_time=$(python3 -c "import sys; s = float(sys.argv[1]); assert 0 < s <= 1000; print(0.2 / s)" "$speed" 2>/dev/null) ||
  { echo "demo: KVP_DEMO_SPEED must be a number in (0, 1000], not '$speed'" >&2; exit 1; }
vision="${KVP_DEMO_VISION:-rendered}"
scene="$root/models/bartender/scene.json"

case "$vision" in
  rendered) vision_bins=(kvp kvp-vision) ;;
  truth) vision_bins=(kvp-fake-vision) ;;
  *) echo "demo: KVP_DEMO_VISION is '$vision': expected rendered or truth" >&2; exit 1 ;;
esac
for b in kvp-server kvp-fake-robot "${vision_bins[@]}"; do
  if [[ ! -x "$bin/$b" ]]; then
    echo "demo: $bin/$b is missing: build first (cmake --preset release && cmake --build --preset release)" >&2
    exit 1
  fi
done
command -v python3 >/dev/null || { echo "demo: python3 is needed (deploy/setup.sh installs it)" >&2; exit 1; }

work="$(mktemp -d "${TMPDIR:-/tmp}/kvp-demo.XXXXXX")"
pids=()
cleanup() {
  local status=$?
  for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  done
  if [[ "${KVP_DEMO_KEEP:-0}" == 1 || $status -ne 0 ]]; then
    echo "demo: logs, plan and trace in $work"
  else
    rm -rf "$work"
  fi
  exit $status
}
trap cleanup EXIT
trap 'exit 130' INT TERM

python3 -c 'import json, sys; t = json.loads(sys.argv[1]); print(json.dumps({"isEmptyBottle": t}))' "$truth" \
  >"$work/truth.json" 2>/dev/null || { echo "demo: KVP_DEMO_TRUTH is not a JSON object: $truth" >&2; exit 1; }

echo "== kvp demo: the bartender on DDS domain $domain (work folder $work)"
if [[ "$vision" == rendered ]]; then
  # What the camera sees: one RGB-D frame of the scene, the bottles as the truth says.
  KVP_CACHE="$work/volume_cache" "$bin/kvp" vision render --scene "$scene" --truth "$work/truth.json" \
    --out "$work/frames" --clutter 2 >"$work/render.log" 2>&1 ||
    { echo "demo: kvp vision render failed:" >&2; cat "$work/render.log" >&2; exit 1; }
  mv "$work/frames/rgb.png" "$work/frames/frame_rgb.png"
  mv "$work/frames/depth.png" "$work/frames/frame_depth.png"
fi
start=$(date +%s.%N)
"$bin/kvp-server" --listen 127.0.0.1:0 --port-file "$work/port" --scene "$scene" --model-root "$root/models" \
  --cache-folder "$work/volume_cache" --store "sqlite:$work/kvp.db" --dds-domain "$domain" >"$work/server.log" 2>&1 &
pids+=($!)
"$bin/kvp-fake-robot" --scene "$scene" --dds-domain "$domain" --rate 500 --gripper-time "$gripper_time" \
  >"$work/robot.log" 2>&1 &
pids+=($!)
if [[ "$vision" == rendered ]]; then
  "$bin/kvp-vision" --scene "$scene" --frames "$work/frames" --dds-domain "$domain" >"$work/vision.log" 2>&1 &
else
  "$bin/kvp-fake-vision" --scene "$scene" --truth "$work/truth.json" --dds-domain "$domain" >"$work/vision.log" 2>&1 &
fi
pids+=($!)

for _ in $(seq 300); do
  [[ -s "$work/port" ]] && break
  kill -0 "${pids[0]}" 2>/dev/null || { echo "demo: kvp-server exited:" >&2; cat "$work/server.log" >&2; exit 1; }
  sleep 0.1
done
[[ -s "$work/port" ]] || { echo "demo: kvp-server did not listen within 30 s" >&2; exit 1; }
port="$(cat "$work/port")"
vision_name=$([[ "$vision" == rendered ]] && echo "kvp-vision on $work/frames" || echo kvp-fake-vision)
echo "   kvp-server on http://127.0.0.1:$port (pid ${pids[0]}), kvp-fake-robot (pid ${pids[1]}), $vision_name (pid ${pids[2]})"

# The client: HTTP and JSON in python3 (standard library only).
KVP_URL="http://127.0.0.1:$port" KVP_WORK="$work" KVP_START="$start" KVP_SERVER_PID="${pids[0]}" KVP_DEMO_SPEED="$speed" python3 - "$work/truth.json" <<'EOF'
import json, os, sys, time, urllib.error, urllib.request

url, work = os.environ["KVP_URL"], os.environ["KVP_WORK"]
truth = json.load(open(sys.argv[1]))["isEmptyBottle"]

def call(method, path, body=None, timeout=60):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url + path, data=data, method=method, headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            text = r.read().decode()
            return r.status, (json.loads(text) if r.headers.get_content_type() == "application/json" else text)
    except urllib.error.HTTPError as e:
        text = e.read().decode()
        try:
            return e.code, json.loads(text)
        except ValueError:
            return e.code, text

def server_cpu():
    """kvp-server's CPU time so far (s), from /proc; 0 where there is none."""
    try:
        fields = open(f"/proc/{os.environ['KVP_SERVER_PID']}/stat").read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return 0.0

def fail(message):
    print("demo: " + message, file=sys.stderr)
    sys.exit(1)

def wait_for(what, seconds, check):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            value = check()
            if value:
                return value
        except (urllib.error.URLError, ConnectionError, OSError):
            pass
        time.sleep(0.1)
    fail(f"{what}: not within {seconds} s")

wait_for("the scene loaded (GET /v1/ready)", 120, lambda: call("GET", "/v1/ready")[0] == 200)
robots = wait_for("the fake robot's joint states (GET /v1/robots)", 30,
                  lambda: [r["robot"] for r in call("GET", "/v1/robots")[1]["robots"] if r["live"]])
print(f"   robots live over DDS: {', '.join(robots)}")

# The plan: the bartender domain on the server's scene (its geometry answers the externs).
t0 = time.monotonic()
status, plan = call("POST", "/v1/plan", {"domain": "bartender/domain.kvp", "problem": "scene"}, timeout=120)
plan_ms = (time.monotonic() - t0) * 1000
json.dump(plan, open(os.path.join(work, "plan.json"), "w"), indent=1)
if status != 200 or plan.get("status") != "solved":
    fail(f"POST /v1/plan: HTTP {status}: {json.dumps(plan)[:400]}")
plan_id = plan["plan_id"]
_, text = call("GET", f"/v1/plans/{plan_id}?format=text")
print(f"\n== plan {plan_id} (POST /v1/plan, problem \"scene\"; {plan_ms:.1f} ms over HTTP)")
print("   " + text.rstrip().replace("\n", "\n   "))

status, started = call("POST", "/v1/execute", {"plan_id": plan_id, "speed": float(os.environ["KVP_DEMO_SPEED"])})
if status != 202:
    fail(f"POST /v1/execute: HTTP {status}: {started}")
xid = started["execution_id"]
print(f"\n== execution {xid} (POST /v1/execute, over DDS)")
t0, cpu0 = time.monotonic(), server_cpu()
execution = wait_for("the execution's end (GET /v1/executions/%s)" % xid, 300,
                     lambda: (lambda e: e if e["state"] not in ("pending", "running") else None)(
                         call("GET", f"/v1/executions/{xid}")[1]))
wall, cpu = time.monotonic() - t0, server_cpu() - cpu0
json.dump(execution, open(os.path.join(work, "execution.json"), "w"), indent=1)

ends = {}  # node -> end of its latest run, for the timeline
for e in execution["trace"]:
    if e["kind"] == "ended":
        ends[e["node"]] = e["t"]
for e in execution["trace"]:
    kind = e["kind"]
    if kind == "action":
        end = ends.get(e.get("node"))
        until = f"-{end:7.3f} s" if end is not None else " (did not end)"
        print(f"   {e['t']:7.3f}{until}  {e['text']}")
    elif kind == "sensed":
        print(f"   {e['t']:7.3f} s    sensed {e['text']} = {e['value']}  ({e.get('source', '')})")
    elif kind == "branch":
        print(f"   {e['t']:7.3f} s    branch: {e.get('text', '')} -> {e.get('value', '')}")
    elif kind in ("replan", "failure", "stop"):
        print(f"   {e['t']:7.3f} s    {kind}: {e.get('text', '')} {e.get('value', '')} {e.get('robot', '')}")

# Where each bottle ended: its last putDown in the trace, else where it stood.
scene = call("GET", "/v1/scene")[1]["scene"]
at = {o["name"]: o.get("at", "?") for o in scene["objects"]}
stood = dict(at)
for e in execution["trace"]:
    if e["kind"] == "ended" and e["text"].startswith("putDown("):
        _, obj, place = [s.strip() for s in e["text"][len("putDown("):-1].split(",")]
        at[obj] = place
moves = sum(1 for e in execution["trace"] if e["kind"] == "moved")
print(f"\n== result: {execution['state']}{(' (' + execution['reason'] + ')') if execution.get('reason') else ''};"
      f" {moves} motions, {execution['replans']} replans, execution {execution['duration']:.2f} s"
      f" (speed {os.environ.get('KVP_DEMO_SPEED', '10')}); wall {wall:.2f} s, kvp-server CPU {cpu:.2f} s")
print("   branch taken (sensed): " + ", ".join(f"{k} = {v}" for k, v in sorted(execution["sensed"].items())))
# Both arms at once: the actions' makespan against one action at a time, as
# executed (the trace) and as the plan's schedule has that branch.
planned = ""
for b in (plan.get("schedule") or {}).get("branches", []):
    if all(execution["sensed"].get(o["fact"]) == o["outcome"] for o in b["outcomes"]):
        planned = (f"; planned {b['makespan_s']:.1f} s of {b['sequential_s']:.1f} s"
                   f" ({b['makespan_s'] / max(b['sequential_s'], 1e-9):.2f})")
        break
if execution.get("sequential_duration"):
    print(f"   arms at once: makespan {execution['makespan']:.2f} s, one action at a time "
          f"{execution['sequential_duration']:.2f} s ({execution['makespan'] / execution['sequential_duration']:.2f})"
          f" at speed {os.environ.get('KVP_DEMO_SPEED', '10')}{planned}")
seen = [line.strip() for line in open(os.path.join(work, "vision.log")) if line.startswith("frame ")]
if seen:
    print("   what kvp-vision saw: " + seen[-1].split(": ", 1)[1])
ok = execution["state"] == "succeeded"
for name in sorted(at):
    empty = truth.get(name)
    if empty is None:
        attrs = next(o for o in scene["objects"] if o["name"] == name).get("attributes", {})
        empty = attrs.get("isEmptyBottle")
    want = "dishwasher" if empty else stood[name]
    good = at[name] == want
    ok = ok and good
    print(f"   {name:8s} {'empty' if empty else 'full ':5s} {stood[name]:>10s} -> {at[name]:<10s} {'ok' if good else 'WRONG (expected ' + want + ')'}")

# The plan's timing, as the KVP paper's Table II (kvp::timing::tableII).
timing = plan.get("stats", {}).get("timing", {})
ms = lambda k: timing.get(k, {}).get("ms", 0.0)
count = lambda k: timing.get(k, {}).get("count", 0)
rows = [("total domain definition", ms("domain definition")),
        ("  of which volume simplification", ms("domain definition/volume simplification")),
        ("total planning", ms("planning")),
        ("  of which motion planning and inverse kinematics", ms("planning/motion planning and inverse kinematics")),
        ("  of which robot volume computations", ms("planning/robot volume computations")),
        ("  of which swept volume simplification", ms("planning/swept volume simplification")),
        ("  of which collision checking", ms("planning/collision checking")),
        ("  of which scheduling the arms at once", ms("planning/schedule"))]
print("\n== timing of plan %s (KVP paper, Table II)" % plan_id)
for label, value in rows:
    print(f"  {label:<46s} {value:12.3f} ms")
print(f"  {'calls to path generation':<46s} {count('planning/path generation calls'):12d}")
schedule = plan.get("schedule")
if schedule:
    print(f"  arms at once: slowest branch {schedule['worst_makespan_s']:.1f} s, one at a time "
          f"{schedule['worst_sequential_s']:.1f} s; {schedule['overlapping_pairs']} overlapping pairs")
print(f"  {'collision checks':<46s} {count('planning/collision check calls'):12d}")
print(f"\n== demo {'passed' if ok else 'FAILED'}: wall {time.time() - float(os.environ['KVP_START']):.1f} s from start")
sys.exit(0 if ok else 1)
EOF
