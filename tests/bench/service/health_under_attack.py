#!/usr/bin/env python3
# Health latency while hostile connections are held (not run by ctest):
#   tests/bench/service/health_under_attack.py PORT SILENT TRICKLING PROBES
# SILENT connections that never send a byte, TRICKLING ones that send a
# request line and then one byte a second (reconnecting when cut), then
# PROBES health requests on new connections, 20 ms apart; prints how many
# failed and the p50 / p99 / max latency. Start kvp-server first, e.g.
#   build/bench/bin/kvp-server --listen 127.0.0.1:8080 --store memory
import socket, sys, time, http.client, threading
port = int(sys.argv[1]); silent = int(sys.argv[2]); trickle = int(sys.argv[3]); probes = int(sys.argv[4])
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
ts = [threading.Thread(target=trickler, daemon=True) for _ in range(trickle)]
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
print(f"{silent} silent + {trickle} trickling connections: {probes} probes, {fails} failed, p50 {p(0.5):.2f} ms, p99 {p(0.99):.2f} ms, max {lat[-1]:.2f} ms")
