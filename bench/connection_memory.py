#!/usr/bin/env python3
"""Resident memory of many connections: starts pdeface-server with its defaults,
opens N connections that each send MODE, waits 3 s, prints VmRSS / VmHWM and the thread
count, closes them and prints VmRSS again.

  bench/connection_memory.py [--server PATH] N MODE [PATH]
    MODE idle: GET /PATH (default healthz) answered, the connection then kept open
         body: POST /nowhere with Content-Length 65536 and 65,000 bytes of it
         head: a head of 28 KB, unfinished
"""
import argparse
import resource
import socket
import time

from bench_server import mem, start_server


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--server", default="build/server/pdeface-server")
    ap.add_argument("n", type=int)
    ap.add_argument("mode", choices=["idle", "body", "head"])
    ap.add_argument("path", nargs="?", default="healthz")
    a = ap.parse_args()
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    resource.setrlimit(resource.RLIMIT_NOFILE, (min(hard, max(soft, 2 * a.n + 64)), hard))
    p, port = start_server(a.server)
    time.sleep(0.5)
    print("ready", mem(p.pid, threads=True))
    socks = []
    for _ in range(a.n):
        s = socket.create_connection(("127.0.0.1", port))
        socks.append(s)
        if a.mode == "idle":
            s.sendall(("GET /%s HTTP/1.1\r\nHost: x\r\n\r\n" % a.path).encode())
        elif a.mode == "body":
            s.sendall(b"POST /nowhere HTTP/1.1\r\nHost: x\r\nContent-Length: 65536\r\n\r\n" + b" " * 65000)
        else:
            s.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n" + (b"X-Q: " + b"q" * 7000 + b"\r\n") * 4)
    time.sleep(3)
    print(a.mode, a.n, mem(p.pid, threads=True))
    for s in socks:
        s.close()
    time.sleep(1)
    print("closed", mem(p.pid, threads=True))
    p.terminate()
    p.wait()


if __name__ == "__main__":
    main()
