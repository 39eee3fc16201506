#!/usr/bin/env python3
"""Where an uncached /v1/face reply's time goes, from the outside: sends N unique requests (the
sample face's two AUs at weights no earlier request used, so every one is built) over one
keep-alive connection per client and prints, per stage, the median over the replies:

  solve_ms    basis, solve and mesh (Server-Timing solve)
  encode_ms   the Draco encode (Server-Timing draco)
  write_ms    the glb around it, ETag and reply (Server-Timing build - solve - draco)
  http_ms     request parsing, routing, sending, the client's read (latency - build)
  latency_ms  request written to last byte read, at the client

With --clients C (threads, each its own connection) it prints the replies per second too.

  bench/uncached_stages.py --port P [--requests 200] [--clients 1] [--seed 1] [--query EXTRA]
"""
import argparse
import http.client
import re
import statistics
import threading
import time


def run_client(port, weights, extra, out):
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
    for a, b in weights:
        path = "/v1/face?aus=AU6:%.6f,AU12:%.6f&format=glb&compression=draco%s" % (a, b, extra)
        t0 = time.perf_counter()
        conn.request("GET", path)
        r = conn.getresponse()
        body = r.read()
        latency = 1000 * (time.perf_counter() - t0)
        timing = dict(re.findall(r"(\w+);dur=([0-9.]+)", r.getheader("Server-Timing", "")))
        if r.status != 200 or r.getheader("X-Cache") != "miss" or "build" not in timing:
            raise SystemExit("uncached_stages: %s gave %d, X-Cache %s" % (path, r.status, r.getheader("X-Cache")))
        out.append((latency, {k: float(v) for k, v in timing.items()}, len(body), int(r.getheader("X-Vertex-Count", "0"))))
    conn.close()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--requests", type=int, default=200, help="per client")
    ap.add_argument("--clients", type=int, default=1)
    ap.add_argument("--seed", type=int, default=1, help="a run with another seed asks other weights")
    ap.add_argument("--query", default="", help="appended to each request's query, e.g. &part=avatar")
    a = ap.parse_args()
    results = [[] for _ in range(a.clients)]
    threads = []
    for c in range(a.clients):
        # Distinct weights per seed, client and request: never a cache hit.
        base = (a.seed * 64 + c) * a.requests
        w = [(0.05 + 0.9 * ((base + i) * 0.6180339887 % 1.0), 0.05 + 0.9 * ((base + i) * 0.7548776662 % 1.0))
             for i in range(a.requests)]
        threads.append(threading.Thread(target=run_client, args=(a.port, w, a.query, results[c])))
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - t0
    rows = [r for rs in results for r in rs]
    if len(rows) != a.clients * a.requests:
        raise SystemExit("uncached_stages: a client failed")

    def med(f):
        return statistics.median(f(r) for r in rows)

    print("requests %d\nclients %d\nbytes %d\nvertices %d" % (len(rows), a.clients, rows[0][2], rows[0][3]))
    print("solve_ms %.3f" % med(lambda r: r[1]["solve"]))
    print("encode_ms %.3f" % med(lambda r: r[1].get("draco", 0.0)))
    print("write_ms %.3f" % med(lambda r: r[1]["build"] - r[1]["solve"] - r[1].get("draco", 0.0)))
    print("build_ms %.3f" % med(lambda r: r[1]["build"]))
    print("http_ms %.3f" % med(lambda r: r[0] - r[1]["build"]))
    print("latency_ms %.3f" % med(lambda r: r[0]))
    print("replies_per_s %.1f" % (len(rows) / wall))


if __name__ == "__main__":
    main()
