#!/usr/bin/env python3
"""Resident-memory cost of single requests: for each request, starts a fresh
pdeface-server with its defaults, sends /healthz, reads VmRSS, sends the request, reads VmHWM,
and prints the growth (MiB) beside the reply's status and size. The work-budget bounds in
server/face_service.cpp and server/rig_service.cpp are calibrated against these figures.

  bench/request_peaks.py [--server PATH] [--gzip] TARGET...   (TARGET: /v1/face?..., or
                                                        "POST /v1/animate {json}"; --gzip sends
                                                        Accept-Encoding: gzip)
"""
import argparse
import socket
import time

from bench_server import mem, read_reply, start_server


def exchange(port, data):
    s = socket.create_connection(("127.0.0.1", port), timeout=120)
    s.sendall(data)
    s.shutdown(socket.SHUT_WR)
    return read_reply(s, chunk=1 << 20)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--server", default="build/server/pdeface-server")
    ap.add_argument("--gzip", action="store_true", help="send Accept-Encoding: gzip")
    ap.add_argument("targets", nargs="+")
    a = ap.parse_args()
    coding = "Accept-Encoding: gzip\r\n" if a.gzip else ""
    for t in a.targets:
        p, port = start_server(a.server)
        exchange(port, b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
        time.sleep(0.3)
        before = mem(p.pid)
        if t.startswith("POST "):
            path, body = t[5:].split(" ", 1)
            data = ("POST %s HTTP/1.1\r\nHost: x\r\n%sContent-Type: application/json\r\nContent-Length: %d\r\n\r\n" %
                    (path, coding, len(body))).encode() + body.encode()
        else:
            data = ("GET %s HTTP/1.1\r\nHost: x\r\n%s\r\n" % (t, coding)).encode()
        got = exchange(port, data)
        after = mem(p.pid)
        head = got.find(b"\r\n\r\n")
        print("%-64s %s %10d B  VmRSS before %5.1f  VmHWM %5.1f  growth %5.1f MiB" %
              (t[:64], got[9:12].decode(), len(got) - head - 4, before["VmRSS"], after["VmHWM"],
               after["VmHWM"] - before["VmRSS"]), flush=True)
        p.terminate()
        p.wait()


if __name__ == "__main__":
    main()
