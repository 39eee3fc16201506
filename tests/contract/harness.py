"""Shared by the contract, conventions and names tests: the real pdeface-server binary on a
free loopback port, raw HTTP/1.1 requests (http.client: no decompression, so the bytes on the
wire are what is checked), proto/openapi.yaml read with PyYAML, and a .glb reader."""
import http.client
import json
import os
import re
import signal
import struct
import subprocess
import sys
import tempfile
import time

import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OPENAPI = os.environ.get("PDEFACE_OPENAPI", os.path.join(ROOT, "proto", "openapi.yaml"))
WEB_ROOT = os.path.join(ROOT, "clients", "web")
ORIGIN = "http://page.example:5173"


def openapi():
    with open(OPENAPI, encoding="utf-8") as f:
        return yaml.safe_load(f)


class Reply:
    def __init__(self, status, headers, body):
        self.status = status
        self.headers = headers  # lower-case name -> list of values
        self.body = body

    def header(self, name):
        values = self.headers.get(name.lower())
        return None if not values else ", ".join(values)

    def media_type(self):
        ct = self.header("Content-Type") or ""
        return ct.split(";")[0].strip().lower()

    def json(self):
        return json.loads(self.body.decode("utf-8"))


class Server:
    """pdeface-server (PDEFACE_SERVER) with the bundled models, the web root and one CORS origin."""

    def __init__(self, extra_args=()):
        binary = os.environ["PDEFACE_SERVER"]
        self.log = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(
            [binary, "--port", "0", "--web-root", WEB_ROOT, "--cors-origin", ORIGIN, *extra_args],
            stdout=subprocess.DEVNULL, stderr=self.log)
        self.port = None
        deadline = time.monotonic() + 120
        text = ""
        while time.monotonic() < deadline:
            self.log.seek(0)
            text = self.log.read().decode("utf-8", "replace")
            m = re.search(r"listening on http://127\.0\.0\.1:(\d+)", text)
            if m and "ready:" in text:
                self.port = int(m.group(1))
                break
            if self.proc.poll() is not None:
                break
            time.sleep(0.1)
        if self.port is None:
            self.proc.kill()
            raise RuntimeError("the server did not become ready:\n" + text)

    def request(self, method, target, body=None, headers=None):
        conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=120)
        h = dict(headers or {})
        if isinstance(body, (dict, list)):
            body = json.dumps(body).encode()
            h.setdefault("Content-Type", "application/json")
        conn.request(method, target, body=body, headers=h)
        r = conn.getresponse()
        data = r.read()
        hs = {}
        for k, v in r.getheaders():
            hs.setdefault(k.lower(), []).append(v)
        conn.close()
        return Reply(r.status, hs, data)

    def stop(self):
        self.proc.send_signal(signal.SIGTERM)
        try:
            rc = self.proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            raise
        if rc != 0:
            self.log.seek(0)
            raise RuntimeError("the server exited with %d:\n%s" % (rc, self.log.read().decode("utf-8", "replace")))


def glb_json(data):
    """The JSON chunk of a .glb (or the document of a .gltf)."""
    if data[:4] != b"glTF":
        return json.loads(data.decode("utf-8"))
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    if version != 2 or length != len(data):
        raise ValueError("not a glTF 2.0 binary of its stated length")
    chunk_len, chunk_type = struct.unpack_from("<II", data, 12)
    if chunk_type != 0x4E4F534A:
        raise ValueError("the first chunk is not JSON")
    return json.loads(data[20:20 + chunk_len].decode("utf-8"))


class Checks:
    """Collects failures instead of stopping at the first, and exits 1 when there were any."""

    def __init__(self, name):
        self.name = name
        self.failures = []
        self.count = 0

    def check(self, ok, what):
        self.count += 1
        if not ok:
            self.failures.append(what)
            print("FAIL " + what, flush=True)
        return ok

    def finish(self):
        print("%s: %d checks, %d failed" % (self.name, self.count, len(self.failures)))
        sys.exit(1 if self.failures else 0)
