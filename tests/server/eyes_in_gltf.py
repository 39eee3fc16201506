#!/usr/bin/env python3
"""The eyes of a served avatar (a .gltf with embedded buffers, or an uncompressed .glb) as a
viewer sees them from the front: rays along -z through each eye, at the pupil's centre, across
the iris (0.6 of its half-width to either side) and just outside it (its half-width + 1 mm),
must first meet the pupil, the iris and the sclera ("eye" material) there; and the materials
must draw a white-ish sclera, an iris unlike it and a dark pupil.

usage: eyes_in_gltf.py FILE... ; exits 1, naming the eye and the ray, on the first miss.
"""
import base64
import json
import struct
import sys


def load(path):
    data = open(path, "rb").read()
    if data[:4] == b"glTF":
        n = struct.unpack_from("<I", data, 12)[0]
        doc = json.loads(data[20:20 + n])
        off = 20 + n
        bin_len = struct.unpack_from("<I", data, off)[0]
        buffers = [data[off + 8:off + 8 + bin_len]]
    else:
        doc = json.loads(data)
        buffers = [base64.b64decode(b["uri"].split(",", 1)[1]) for b in doc["buffers"]]
    return doc, buffers


def accessor(doc, buffers, i):
    a = doc["accessors"][i]
    v = doc["bufferViews"][a["bufferView"]]
    buf = buffers[v["buffer"]]
    start = v.get("byteOffset", 0) + a.get("byteOffset", 0)
    width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3}[a["type"]]
    fmt = {5126: "f", 5125: "I", 5123: "H", 5121: "B"}[a["componentType"]]
    size = struct.calcsize(fmt)
    stride = v.get("byteStride", size * width)
    out = []
    for k in range(a["count"]):
        vals = struct.unpack_from("<%d%s" % (width, fmt), buf, start + k * stride)
        out.append(vals if width > 1 else vals[0])
    return out


def meshes(doc, buffers):
    """name -> (material name, positions, triangles), each node's mesh in the model frame (no node transforms)."""
    out = {}
    for m in doc["meshes"]:
        p = m["primitives"][0]
        pos = accessor(doc, buffers, p["attributes"]["POSITION"])
        idx = accessor(doc, buffers, p["indices"])
        out[m["name"]] = (doc["materials"][p["material"]]["name"], pos, [idx[t:t + 3] for t in range(0, len(idx), 3)])
    return out


def first_hit(parts, x, y):
    """The material and mesh of the nearest surface (largest z) a ray along -z through (x, y) meets."""
    best = (-1e9, "", "")
    for name, (mat, pos, tris) in parts.items():
        for t in tris:
            a, b, c = pos[t[0]], pos[t[1]], pos[t[2]]
            if x < min(a[0], b[0], c[0]) or x > max(a[0], b[0], c[0]) or y < min(a[1], b[1], c[1]) or y > max(a[1], b[1], c[1]):
                continue
            area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
            if area == 0:
                continue
            w0 = ((b[0] - x) * (c[1] - y) - (b[1] - y) * (c[0] - x)) / area
            w1 = ((c[0] - x) * (a[1] - y) - (c[1] - y) * (a[0] - x)) / area
            w2 = 1 - w0 - w1
            if w0 < 0 or w1 < 0 or w2 < 0:
                continue
            z = w0 * a[2] + w1 * b[2] + w2 * c[2]
            if z > best[0]:
                best = (z, mat, name)
    return best[1], best[2]


def luminance(doc, name):
    for m in doc["materials"]:
        if m["name"] == name:
            r, g, b = m["pbrMetallicRoughness"]["baseColorFactor"][:3]
            return 0.2126 * r + 0.7152 * g + 0.0722 * b
    raise SystemExit("no material " + name)


def check(path):
    doc, buffers = load(path)
    parts = meshes(doc, buffers)
    lum = {n: luminance(doc, n) for n in ("eye", "iris", "pupil")}
    if not (lum["eye"] > 0.6 and lum["pupil"] < 0.05 and lum["eye"] - lum["iris"] > 0.3):
        raise SystemExit("%s: the materials' luminances (linear) %s: want sclera > 0.6, pupil < 0.05, iris 0.3 below the sclera" % (path, lum))
    for side in ("left", "right"):
        iris = parts["iris_" + side][1]
        pupil = parts["pupil_" + side][1]
        cx = sum(p[0] for p in pupil) / len(pupil)
        cy = sum(p[1] for p in pupil) / len(pupil)
        half = (max(p[0] for p in iris) - min(p[0] for p in iris)) / 2
        rays = [(0, "pupil"), (-0.6 * half, "iris"), (0.6 * half, "iris"), (-(half + 0.001), "eye"), (half + 0.001, "eye")]
        seen = []
        for dx, want in rays:
            mat, name = first_hit(parts, cx + dx, cy)
            seen.append("%+.1f mm: %s" % (1e3 * dx, name or "nothing"))
            if mat != want:
                raise SystemExit("%s: %s eye, ray %+.1f mm from the pupil's centre meets %s (%s), want %s" %
                                 (path, side, 1e3 * dx, name or "nothing", mat, want))
        print("ok: %s %s eye (iris %.1f mm across): %s" % (path.rsplit("/", 1)[-1], side, 2e3 * half, "; ".join(seen)))


for f in sys.argv[1:]:
    check(f)
