#!/usr/bin/env python3
"""Peak resident memory of pdeface-server under a random request mix.

Starts the server (or takes --port of a running one with --pid), sends N random requests
from C client threads -- ordinary ones (faces with random AUs, weights, resolutions and
formats; POST /v1/synthesize; rigs; the JSON routes) mixed with the red-team cases of
tests/hardening/ (multi-range headers, bodies over the cap chunked and not, gzip bodies, header
floods, long request lines, trickled heads, pipelined and smuggled requests, repeated AUs)
-- then prints VmRSS / VmHWM of the server from /proc and the status counts.

With --slow-readers N, N more clients keep asking for --slow-target (the default rig, 19 MB)
and read it at --slow-rate bytes a second (reconnecting when the server drops them), and an
uncached face is timed idle before the mix and again while they read (the ratio is printed).
With --reload-every S (and --admin-token) the models are reloaded by POST /admin/reload every
S seconds, with --sighup-every S by SIGHUP. After the load the resident set is sampled for
10 s (idle RSS against the start-up figure).

  bench/hostile_mix.py [--requests N] [--clients C] [--large-fraction F] [--server PATH] [--seed S]
                       [--slow-readers N] [--reload-every S] [--sighup-every S] [--admin-token T]
                       [-- server args]
"""
import argparse
import collections
import os
import random
import re
import signal
import socket
import sys
import threading
import time

from bench_server import mem, read_reply, start_server

AUS = ["AU1", "AU2", "AU4", "AU5", "AU6", "AU7", "AU9", "AU10", "AU12", "AU15", "AU17", "AU20", "AU23", "AU25", "AU26",
       "L12", "R12", "L6", "R6"]


def face_target(rng, large):
    n = rng.randint(0, 5)
    aus = ",".join("%s:%.2f" % (a, rng.random()) for a in rng.sample(AUS, n))
    q = ["aus=" + aus] if aus else []
    if rng.random() < large:
        # Up to the largest grid the default work budget admits (24 x 146), and beyond it
        # (refused with 400 before anything is built).
        q.append("u_per_patch=%d" % rng.choice([2, 4, 8, 16, 24, 32, 64]))
        q.append("v_samples=%d" % rng.choice([8, 16, 32, 64, 128, 146, 256, 512]))
    q.append("format=" + rng.choice(["glb", "glb", "gltf", "obj"]))
    if rng.random() < 0.5:
        q.append("compression=none")
    return "/v1/face?" + "&".join(q)


def get(target, extra=""):
    return ("GET %s HTTP/1.1\r\nHost: x\r\n%s\r\n" % (target, extra)).encode()


def post(target, body, extra="", ctype="application/json"):
    return ("POST %s HTTP/1.1\r\nHost: x\r\nContent-Type: %s\r\nContent-Length: %d\r\n%s\r\n" %
            (target, ctype, len(body), extra)).encode() + body


def hostile(rng, large):
    """One red-team request (bytes to send, and how: 'plain', 'trickle')."""
    kind = rng.randrange(13)
    if kind == 0:
        return get(face_target(rng, large), "Range: bytes=0-" + ",0-" * 2700 + "\r\n"), "plain"
    if kind == 1:
        return get("/v1/rig?aus=AU12,AU4,AU1", "Range: bytes=0-" + ",0-" * 20 + "\r\n"), "plain"
    if kind == 2:
        head = b"POST /nowhere HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n"
        chunk = b"10000\r\n" + b" " * 65536 + b"\r\n"
        return head + chunk * 48, "plain"
    if kind == 3:
        return (b"POST /v1/synthesize HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                b"Content-Length: 300000000\r\n\r\n" + b"{" * 200000), "plain"
    if kind == 4:
        return post("/v1/synthesize", b"\x1f\x8b" + os.urandom(60000), "Content-Encoding: gzip\r\n"), "plain"
    if kind == 5:
        return b"GET /healthz HTTP/1.1\r\nHost: x\r\n" + (b"X-Pad: " + b"p" * 8000 + b"\r\n") * 300, "plain"
    if kind == 6:
        return b"GET /" + b"a" * 1000000, "plain"
    if kind == 7:
        return get("/healthz", "X-Slow: " + "s" * 40 + "\r\n"), "trickle"
    if kind == 8:
        return get("/healthz") + get("/readyz") + get(face_target(rng, large)), "plain"
    if kind == 9:
        smuggled = get("/v1/face?aus=AU12:0.31")
        return ("GET /healthz HTTP/1.1\r\nHost: x\r\nContent-Length: %d\r\n\r\n" % len(smuggled)).encode() + smuggled, "plain"
    if kind == 10:
        return get("/v1/face?aus=" + ",".join(["AU12:1"] * 128)), "plain"
    if kind == 11:
        return get("/v1/models/" + "a" * 8000), "plain"
    return post("/v1/synthesize", b'{"aus": {"AU12": 0.5}}', ctype="text/plain"), "plain"


def ordinary(rng, large):
    kind = rng.randrange(10)
    if kind < 5:
        return get(face_target(rng, large)), "plain"
    if kind == 5:
        aus = {a: round(rng.random(), 2) for a in rng.sample(AUS, rng.randint(0, 4))}
        import json
        return post("/v1/synthesize", json.dumps({"aus": aus, "format": rng.choice(["glb", "obj"])}).encode()), "plain"
    if kind == 6:
        if rng.random() < large:
            return get(rng.choice(["/v1/rig", "/v1/rig?compression=meshopt", "/v1/rig?format=gltf&aus=AU12,AU4"])), "plain"
        return get("/v1/rig?aus=" + ",".join(rng.sample(["AU1", "AU2", "AU4", "AU6", "AU12", "AU25"], rng.randint(1, 4)))), "plain"
    return get(rng.choice(["/healthz", "/readyz", "/v1/models", "/v1/aus", "/v1/expressions", "/metrics", "/v1/storage"])), "plain"


def exchange(port, data, how, counts, lock):
    try:
        s = socket.create_connection(("127.0.0.1", port), timeout=15)
        s.settimeout(15)
        if how == "trickle":
            for i in range(len(data)):
                s.sendall(data[i:i + 1])
                time.sleep(0.02)
        else:
            try:
                s.sendall(data)
            except OSError:
                pass
            s.shutdown(socket.SHUT_WR)
        got = read_reply(s, limit=64 << 20)
        s.close()
        statuses = re.findall(rb"HTTP/1\.1 (\d{3}) ", got[:200]) or [b"none"]
        key = statuses[0].decode()
    except OSError as e:
        key = "socket:" + type(e).__name__
    with lock:
        counts[key] += 1


def slow_reader(port, target, rate, stop, counts, lock):
    """Asks for `target` and reads it at `rate` bytes a second until `stop`, again and again."""
    while not stop.is_set():
        try:
            s = socket.socket()
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            s.connect(("127.0.0.1", port))
            s.settimeout(30)
            s.sendall(get(target))
            got = 0
            while not stop.is_set():
                d = s.recv(max(1, rate // 10))
                if not d:
                    break
                got += len(d)
                time.sleep(0.1)
            key = "slow:closed" if not stop.is_set() else "slow:kept"
        except OSError as e:
            key = "slow:" + type(e).__name__
        finally:
            s.close()
        with lock:
            counts[key] += 1


def timed_face(port, seq):
    """Seconds to an uncached face's whole reply (weights not asked before) and its status."""
    t = time.time()
    s = socket.create_connection(("127.0.0.1", port), timeout=120)
    s.sendall(get("/v1/face?aus=AU12:0.%04d,AU6:0.5" % seq, "Connection: close\r\n"))
    got = read_reply(s)
    s.close()
    m = re.match(rb"HTTP/1\.1 (\d{3})", got)
    return time.time() - t, (m.group(1).decode() if m else "none")


def median_face(port, first, n=5):
    times, statuses = [], collections.Counter()
    for i in range(n):
        dt, st = timed_face(port, first + i)
        times.append(dt)
        statuses[st] += 1
    return sorted(times)[n // 2], dict(statuses)


def reloads(proc, port, every, sighup_every, token, stop, counts, lock):
    """POST /admin/reload every `every` s (with `token`) and SIGHUP every `sighup_every` s."""
    next_post = time.time() + every if every else None
    next_hup = time.time() + sighup_every if sighup_every else None
    while not stop.is_set():
        now = time.time()
        if next_post and now >= next_post:
            next_post += every
            try:
                s = socket.create_connection(("127.0.0.1", port), timeout=60)
                s.sendall(("POST /admin/reload HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer %s\r\n"
                           "Content-Type: application/json\r\nContent-Length: 0\r\nConnection: close\r\n\r\n" % token).encode())
                got = s.recv(200)
                s.close()
                m = re.match(rb"HTTP/1\.1 (\d{3})", got)
                key = "reload:" + (m.group(1).decode() if m else "none")
            except OSError as e:
                key = "reload:" + type(e).__name__
            with lock:
                counts[key] += 1
        if next_hup and now >= next_hup:
            next_hup += sighup_every
            proc.send_signal(signal.SIGHUP)
            with lock:
                counts["sighup"] += 1
        time.sleep(0.05)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--requests", type=int, default=20000)
    ap.add_argument("--clients", type=int, default=16)
    ap.add_argument("--hostile-fraction", type=float, default=0.3)
    ap.add_argument("--large-fraction", type=float, default=0.3,
                    help="share of faces at a random grid and of rigs of every target (the rest: default grid, few targets)")
    ap.add_argument("--server", default="build/server/pdeface-server")
    ap.add_argument("--seed", type=int, default=13)
    ap.add_argument("--slow-readers", type=int, default=0)
    ap.add_argument("--slow-target", default="/v1/rig")
    ap.add_argument("--slow-rate", type=int, default=1024, help="bytes a second each slow reader takes")
    ap.add_argument("--reload-every", type=float, default=0)
    ap.add_argument("--sighup-every", type=float, default=0)
    ap.add_argument("--admin-token", default="")
    ap.add_argument("server_args", nargs="*")
    a = ap.parse_args()
    if a.admin_token:
        a.server_args = ["--admin-token", a.admin_token] + a.server_args
    def show_bound(line):
        if "memory bound" in line:
            print(line.strip().split("] ", 2)[-1], flush=True)

    proc, port = start_server(a.server, a.server_args, on_line=show_bound)
    threading.Thread(target=lambda: [None for _ in proc.stderr], daemon=True).start()
    start_rss = mem(proc.pid)["VmRSS"]
    print("ready: VmRSS %.1f MiB" % start_rss, flush=True)
    counts = collections.Counter()
    lock = threading.Lock()
    stop = threading.Event()
    idle_face = None
    if a.slow_readers:
        idle_face = median_face(port, 1)
        print("uncached face, idle: %.3f s (median of 5) %s" % idle_face, flush=True)
    side = [threading.Thread(target=slow_reader, args=(port, a.slow_target, a.slow_rate, stop, counts, lock), daemon=True)
            for _ in range(a.slow_readers)]
    if a.reload_every or a.sighup_every:
        side.append(threading.Thread(target=reloads, args=(proc, port, a.reload_every, a.sighup_every, a.admin_token,
                                                            stop, counts, lock), daemon=True))
    for t in side:
        t.start()
    if a.slow_readers:
        time.sleep(3)  # the readers have their replies
        busy_face = median_face(port, 101)
        print("uncached face, beside %d slow readers: %.3f s (median of 5) %s: %.2fx idle" %
              (a.slow_readers, busy_face[0], busy_face[1], busy_face[0] / idle_face[0]), flush=True)
    left = [a.requests]
    peak = [0.0]

    def client(i):
        rng = random.Random(a.seed * 1000 + i)
        while True:
            with lock:
                if left[0] <= 0:
                    return
                left[0] -= 1
            data, how = hostile(rng, a.large_fraction) if rng.random() < a.hostile_fraction else ordinary(rng, a.large_fraction)
            exchange(port, data, how, counts, lock)

    def sampler():
        last = time.time()
        while proc.poll() is None and left[0] > 0:
            peak[0] = max(peak[0], mem(proc.pid)["VmRSS"])
            if time.time() - last > 60:
                last = time.time()
                m = mem(proc.pid)
                print("  %d requests left: VmRSS %.1f MiB, VmHWM %.1f MiB" % (left[0], m["VmRSS"], m["VmHWM"]), flush=True)
            time.sleep(0.2)

    t0 = time.time()
    threads = [threading.Thread(target=client, args=(i,)) for i in range(a.clients)]
    threading.Thread(target=sampler, daemon=True).start()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    if a.slow_readers:
        busy_face = median_face(port, 201)
        print("uncached face, after the mix beside %d slow readers: %.3f s %s: %.2fx idle" %
              (a.slow_readers, busy_face[0], busy_face[1], busy_face[0] / idle_face[0]), flush=True)
    stop.set()
    for t in side:
        t.join(timeout=40)
    took = time.time() - t0
    ended = time.time()
    idle = []
    while time.time() < ended + 10:
        time.sleep(1)
        idle.append(mem(proc.pid)["VmRSS"])
    m = mem(proc.pid)
    print("after %d requests from %d clients in %.0f s: VmHWM (peak) %.1f MiB; VmRSS at start-up %.1f MiB, "
          "1 s after the load %.1f MiB, 10 s after %.1f MiB" %
          (a.requests, a.clients, took, m["VmHWM"], start_rss, idle[0], idle[-1]))
    print("statuses:", dict(sorted(counts.items())))
    try:
        s = socket.create_connection(("127.0.0.1", port), timeout=10)
        s.sendall(get("/metrics"))
        s.shutdown(socket.SHUT_WR)
        body = b""
        while True:
            d = s.recv(65536)
            if not d:
                break
            body += d
        for line in body.decode(errors="replace").splitlines():
            if re.match(r"pdeface_(cache_bytes|cache_entries|basis_bytes|allocator_trims_total) ", line):
                print(line)
        health = b"200 OK" in body[:40]
    except OSError:
        health = False
    proc.terminate()
    rc = proc.wait(timeout=60)
    print("healthy afterwards: %s; exit %d on SIGTERM" % (health, rc))
    return 0 if health and rc == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
