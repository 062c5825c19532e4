#!/usr/bin/env python3
# Health latency while hostile connections are held (not run by ctest):
#   tests/bench/service/health_under_attack.py PORT SILENT TRICKLING PROBES [PLANNERS]
# SILENT connections that never send a byte, TRICKLING ones that send a
# request line and then one byte a second (reconnecting when cut), PLANNERS
# keep-alive connections that post plans back to back (the symbolic
# bartender, p01), then PROBES health requests on new connections, 20 ms
# apart; prints how many failed and the p50 / p99 / max latency, and the
# planners' answers by status. Start kvp-server first, e.g.
#   build/bench/bin/kvp-server --listen 127.0.0.1:8080 --store memory --model-root models
import json, os, socket, sys, time, http.client, threading
port = int(sys.argv[1]); silent = int(sys.argv[2]); trickle = int(sys.argv[3]); probes = int(sys.argv[4])
planners = int(sys.argv[5]) if len(sys.argv) > 5 else 0
here = os.path.dirname(os.path.abspath(__file__))
problem = open(os.path.join(here, "../../../models/domains/bartender-symbolic/p01.kvp")).read()
plan_body = json.dumps({"domain": "bartender-symbolic", "problem": problem})
answers = {}; answers_lock = threading.Lock()
held = []
for _ in range(silent):
    s = socket.create_connection(("127.0.0.1", port)); held.append(s)
stop = False
def trickler():
    s = socket.create_connection(("127.0.0.1", port)); s.sendall(b"GET /v1/health HTTP/1.1\r\n")
    while not stop:
        try: s.sendall(b"X")
        except OSError:
            s = socket.create_connection(("127.0.0.1", port)); s.sendall(b"GET /v1/health HTTP/1.1\r\n")
        time.sleep(1.0)
def planner():
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
    while not stop:
        try:
            c.request("POST", "/v1/plan", plan_body, {"Content-Type": "application/json"}); r = c.getresponse(); r.read()
            key = r.status
        except Exception:
            key = "error"; c = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        with answers_lock: answers[key] = answers.get(key, 0) + 1
ts = [threading.Thread(target=trickler, daemon=True) for _ in range(trickle)]
ts += [threading.Thread(target=planner, daemon=True) for _ in range(planners)]
for t in ts: t.start()
time.sleep(0.5)
lat = []; fails = 0
for _ in range(probes):
    t0 = time.perf_counter()
    try:
        c = http.client.HTTPConnection("127.0.0.1", port, timeout=10); c.request("GET", "/v1/health"); r = c.getresponse(); r.read(); c.close()
        if r.status != 200: fails += 1
    except Exception: fails += 1
    lat.append((time.perf_counter() - t0) * 1000); time.sleep(0.02)
stop = True
lat.sort()
p = lambda q: lat[min(len(lat) - 1, int(q * len(lat)))]
print(f"{silent} silent + {trickle} trickling + {planners} planning connections: {probes} probes, {fails} failed, p50 {p(0.5):.2f} ms, p99 {p(0.99):.2f} ms, max {lat[-1]:.2f} ms")
if planners: print("plan answers by status:", dict(sorted(answers.items(), key=str)))
