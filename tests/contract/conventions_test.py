"""HTTP caching and encoding conventions on every kind of reply of the real pdeface-server:
JSON, static files, meshes, rigs and animations, errors, preflights. What each must carry:
Vary: Accept-Encoding wherever the bytes may be compressed (one Vary header, Origin merged in),
ETag + Last-Modified + Cache-Control on static files with 304s for If-None-Match and
If-Modified-Since, gzip of /v1/rig when asked (the same bytes once decoded, a weak ETag),
the CORS headers the page reads exposed (read from clients/web/js itself), Timing-Allow-Origin,
Content-Disposition with a file name on mesh downloads, and OPTIONS's Allow equal to the
methods the path answers (a 405's Allow, the preflight's Access-Control-Allow-Methods).
usage: PDEFACE_SERVER=build/server/pdeface-server python3 tests/contract/conventions_test.py"""
import glob
import gzip
import os
import re

import harness

checks = harness.Checks("conventions")
ORIGIN = harness.ORIGIN


def vary_tokens(reply):
    values = reply.headers.get("vary", [])
    checks.check(len(values) <= 1, "one Vary header, got %r" % values)
    return [t.strip() for v in values for t in v.split(",")]


def page_headers():
    """Every response header the web page reads (headers.get('...') in clients/web/js)."""
    names = set()
    for path in glob.glob(os.path.join(harness.WEB_ROOT, "js", "*.js")):
        with open(path, encoding="utf-8") as f:
            names.update(m.lower() for m in re.findall(r"headers\.get\(\s*['\"]([^'\"]+)['\"]", f.read()))
    return names


def main():
    s = harness.Server()
    try:
        # JSON: compressible, so Vary, compressed for a client that asks.
        for target in ["/v1/models", "/v1/aus", "/healthz", "/v1/models/no-such-model"]:
            plain = s.request("GET", target)
            checks.check("Accept-Encoding" in vary_tokens(plain), "%s: Vary %r" % (target, plain.header("Vary")))
            z = s.request("GET", target, headers={"Accept-Encoding": "gzip"})
            checks.check("Accept-Encoding" in vary_tokens(z), "%s gzip: Vary %r" % (target, z.header("Vary")))
            if len(plain.body) > 1024:
                checks.check(z.header("Content-Encoding") == "gzip" and gzip.decompress(z.body) == plain.body,
                             "%s: gzip asked, Content-Encoding %r" % (target, z.header("Content-Encoding")))

        # Static files: validators, Cache-Control, Vary, and both conditional forms.
        for target in ["/", "/js/api.js", "/style.css"]:
            r = s.request("GET", target)
            checks.check(r.status == 200, "%s: %d" % (target, r.status))
            etag, modified = r.header("ETag"), r.header("Last-Modified")
            checks.check(etag is not None and re.match(r'^W/"[0-9a-f]+-[0-9a-f]+"$', etag) is not None,
                         "%s: ETag %r" % (target, etag))
            checks.check(modified is not None and modified.endswith(" GMT"), "%s: Last-Modified %r" % (target, modified))
            checks.check(r.header("Cache-Control") == "public, no-cache", "%s: Cache-Control %r" %
                         (target, r.header("Cache-Control")))
            checks.check("Accept-Encoding" in vary_tokens(r), "%s: Vary %r" % (target, r.header("Vary")))
            if etag:
                c = s.request("GET", target, headers={"If-None-Match": etag})
                checks.check(c.status == 304 and c.body == b"" and c.header("ETag") == etag,
                             "%s If-None-Match: %d, ETag %r" % (target, c.status, c.header("ETag")))
                c = s.request("GET", target, headers={"If-None-Match": '"something-else"'})
                checks.check(c.status == 200, "%s other If-None-Match: %d" % (target, c.status))
            if modified:
                c = s.request("GET", target, headers={"If-Modified-Since": modified})
                checks.check(c.status == 304, "%s If-Modified-Since: %d" % (target, c.status))
                c = s.request("GET", target, headers={"If-Modified-Since": "Mon, 01 Jan 2001 00:00:00 GMT"})
                checks.check(c.status == 200, "%s older If-Modified-Since: %d" % (target, c.status))
            z = s.request("GET", target, headers={"Accept-Encoding": "gzip"})
            if z.header("Content-Encoding") == "gzip":
                checks.check(gzip.decompress(z.body) == r.body, "%s: gzip decodes to the file" % target)

        # Meshes: Vary, Cache-Control, Content-Disposition with a file name per format.
        for fmt, ext in [("glb", "glb"), ("gltf", "gltf"), ("obj", "obj")]:
            target = "/v1/face?aus=AU12:0.5&format=%s&u_per_patch=6&v_samples=37" % fmt
            r = s.request("GET", target)
            checks.check(r.status == 200, "%s: %d" % (target, r.status))
            checks.check(r.header("Content-Disposition") == 'inline; filename="ict-hifi-face.%s"' % ext,
                         "%s: Content-Disposition %r" % (target, r.header("Content-Disposition")))
            checks.check("Accept-Encoding" in vary_tokens(r), "%s: Vary %r" % (target, r.header("Vary")))
            checks.check(r.header("Cache-Control") == "public, no-cache", "%s: Cache-Control" % target)
            z = s.request("GET", target, headers={"Accept-Encoding": "gzip"})
            if fmt == "obj":
                checks.check(z.header("Content-Encoding") == "gzip" and gzip.decompress(z.body) == r.body and
                             z.header("ETag") == "W/" + r.header("ETag"),
                             "%s gzip: Content-Encoding %r, ETag %r" % (target, z.header("Content-Encoding"), z.header("ETag")))
        r = s.request("POST", "/v1/synthesize", body={"aus": {"AU12": 0.5}})
        checks.check(r.header("Content-Disposition") == 'inline; filename="ict-hifi-face.glb"',
                     "POST /v1/synthesize: Content-Disposition %r" % r.header("Content-Disposition"))

        # Rigs: the default /v1/rig gzip-compressed when asked, the same bytes decoded.
        plain = s.request("GET", "/v1/rig")
        z = s.request("GET", "/v1/rig", headers={"Accept-Encoding": "gzip, deflate, br"})
        checks.check(plain.status == 200 and z.status == 200, "/v1/rig: %d, %d" % (plain.status, z.status))
        checks.check(plain.header("Content-Encoding") is None, "/v1/rig identity: Content-Encoding %r" %
                     plain.header("Content-Encoding"))
        checks.check(z.header("Content-Encoding") == "gzip", "/v1/rig gzip: Content-Encoding %r" % z.header("Content-Encoding"))
        if z.header("Content-Encoding") == "gzip":
            checks.check(gzip.decompress(z.body) == plain.body, "/v1/rig gzip: decodes to the identity bytes")
            checks.check(len(z.body) < 0.7 * len(plain.body), "/v1/rig gzip: %d bytes of %d" % (len(z.body), len(plain.body)))
            print("GET /v1/rig: %d bytes, gzip %d bytes (%.2fx)" % (len(plain.body), len(z.body), len(plain.body) / len(z.body)))
        checks.check(z.header("ETag") == "W/" + plain.header("ETag"), "/v1/rig gzip: ETag %r vs %r" %
                     (z.header("ETag"), plain.header("ETag")))
        for r in (plain, z):
            checks.check("Accept-Encoding" in vary_tokens(r), "/v1/rig: Vary %r" % r.header("Vary"))
            checks.check(r.header("Content-Disposition") == 'inline; filename="ict-hifi-rig.glb"',
                         "/v1/rig: Content-Disposition %r" % r.header("Content-Disposition"))
        c = s.request("GET", "/v1/rig", headers={"Accept-Encoding": "gzip", "If-None-Match": z.header("ETag") or ""})
        checks.check(c.status == 304, "/v1/rig gzip If-None-Match: %d" % c.status)
        q = s.request("GET", "/v1/rig", headers={"Accept-Encoding": "gzip;q=0, identity"})
        checks.check(q.header("Content-Encoding") is None, "/v1/rig gzip;q=0: Content-Encoding %r" % q.header("Content-Encoding"))
        rng = s.request("GET", "/v1/rig", headers={"Accept-Encoding": "gzip", "Range": "bytes=0-11"})
        checks.check(rng.status == 206 and rng.body == plain.body[:12] and rng.header("Content-Encoding") is None,
                     "/v1/rig Range with gzip: %d, %r" % (rng.status, rng.header("Content-Encoding")))
        a = s.request("POST", "/v1/animate", body={"preset": "thesis", "format": "gltf"}, headers={"Accept-Encoding": "gzip"})
        checks.check(a.status == 200 and a.header("Content-Encoding") == "gzip" and
                     a.header("Content-Disposition") == 'inline; filename="ict-hifi-animation.gltf"',
                     "POST /v1/animate gzip: %d %r %r" % (a.status, a.header("Content-Encoding"), a.header("Content-Disposition")))

        # CORS: every header the page reads is exposed; timing is readable; Vary merges.
        wanted = page_headers() | {"etag", "x-morph-targets", "server-timing", "content-disposition", "x-skipped-aus"}
        for method, target, body in [("GET", "/v1/face?aus=AU12:0.5", None), ("GET", "/v1/rig?aus=AU12&u_per_patch=6&v_samples=37", None),
                                     ("POST", "/v1/synthesize", {"aus": {"AU12": 0.5}}), ("GET", "/v1/models", None),
                                     ("GET", "/v1/face?aus=AU99:1", None)]:
            r = s.request(method, target, body=body, headers={"Origin": ORIGIN})
            checks.check(r.header("Access-Control-Allow-Origin") == ORIGIN, "%s CORS: ACAO %r" %
                         (target, r.header("Access-Control-Allow-Origin")))
            exposed = {h.strip().lower() for h in (r.header("Access-Control-Expose-Headers") or "").split(",")}
            checks.check(wanted <= exposed, "%s CORS: not exposed: %s" % (target, sorted(wanted - exposed)))
            checks.check(r.header("Timing-Allow-Origin") == ORIGIN, "%s: Timing-Allow-Origin %r" %
                         (target, r.header("Timing-Allow-Origin")))
            tokens = vary_tokens(r)
            checks.check("Origin" in tokens and "Accept-Encoding" in tokens, "%s CORS: Vary %r" % (target, tokens))
        r = s.request("GET", "/v1/models", headers={"Origin": "http://elsewhere.example"})
        checks.check(r.header("Access-Control-Allow-Origin") is None and r.header("Timing-Allow-Origin") is None,
                     "another origin: no ACAO or Timing-Allow-Origin")

        # Allow: OPTIONS, the 405 and the preflight agree with what the path answers.
        for path, allow, wrong in [("/v1/face", "GET, HEAD, OPTIONS", "POST"), ("/v1/synthesize", "POST, OPTIONS", "GET"),
                                   ("/v1/rig", "GET, HEAD, OPTIONS", "POST"), ("/v1/animate", "POST, OPTIONS", "GET"),
                                   ("/v1/models/ict-hifi", "GET, HEAD, OPTIONS", "DELETE"), ("/js/api.js", "GET, HEAD, OPTIONS", None)]:
            o = s.request("OPTIONS", path)
            checks.check(o.status == 204 and o.header("Allow") == allow, "OPTIONS %s: %d Allow %r" % (path, o.status, o.header("Allow")))
            p = s.request("OPTIONS", path, headers={"Origin": ORIGIN, "Access-Control-Request-Method": "GET"})
            checks.check(p.header("Access-Control-Allow-Methods") == allow, "preflight %s: %r" %
                         (path, p.header("Access-Control-Allow-Methods")))
            if wrong:
                w = s.request(wrong, path, body=b"{}" if wrong == "POST" else None,
                              headers={"Content-Type": "application/json"} if wrong == "POST" else {})
                checks.check(w.status == 405 and w.header("Allow") == allow, "%s %s: %d Allow %r" %
                             (wrong, path, w.status, w.header("Allow")))
    finally:
        s.stop()
    checks.finish()


if __name__ == "__main__":
    main()
