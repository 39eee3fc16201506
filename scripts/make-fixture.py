#!/usr/bin/env python3
"""Writes the real-data test fixture tests/data/ict-face/ from ICT-FaceKit (MIT).

A subset of the face area (vertices 0..LAST, README "Face Area Details") of the neutral mesh
and a few expression shapes: the vertices inside a front-view box around the inner face (BOX,
source cm), re-indexed in their original order; faces whose corners all lie in the subset;
positions rounded to 3 decimals (10 micrometres, the data is in cm); texture coordinates only
in the neutral. gzip -9 with no name or time stamp, so the output is the same bytes on every run.

usage: scripts/make-fixture.py [SOURCE_DIR] [OUT_DIR]
"""
import gzip
import io
import os
import shutil
import sys

LAST = 9408
SHAPES = ["browDown_L", "browDown_R"]
BOX = (-6.5, 6.5, -9.0, 9.5)  # x_min, x_max, y_min, y_max (cm)


def subset(src):
    """Indices (0-based) of the neutral's vertices kept in the fixture."""
    keep = []
    i = 0
    for line in gzip.open(src, "rt"):
        if line.startswith("v "):
            if i <= LAST:
                x, y = float(line.split()[1]), float(line.split()[2])
                if BOX[0] <= x <= BOX[1] and BOX[2] <= y <= BOX[3]:
                    keep.append(i)
            i += 1
    return keep


def convert(src, dst, with_uv, keep):
    new_index = {old: new + 1 for new, old in enumerate(keep)}
    text = gzip.open(src, "rt").read().splitlines()
    vs, vts, faces = [], [], []
    for line in text:
        p = line.split()
        if not p:
            continue
        if p[0] == "v":
            vs.append(p[1:4])
        elif p[0] == "vt":
            vts.append(p[1:3])
        elif p[0] == "f":
            faces.append(p[1:])
    out = io.StringIO()
    out.write("# ICT-FaceKit face area subset (%d vertices), MIT licence: see LICENSE in this folder\n" % len(keep))
    for i in keep:
        out.write("v %s\n" % " ".join("%.3f" % float(x) for x in vs[i]))
    vt_map = {}
    kept = []
    for f in faces:
        corners = [c.split("/") for c in f]
        if all(int(c[0]) - 1 in new_index for c in corners):
            kept.append(corners)
            if with_uv:
                for c in corners:
                    if len(c) > 1 and c[1] and c[1] not in vt_map:
                        vt_map[c[1]] = len(vt_map) + 1
    if with_uv:
        inv = sorted(vt_map.items(), key=lambda kv: kv[1])
        for old, _ in inv:
            out.write("vt %s\n" % " ".join("%.5f" % float(x) for x in vts[int(old) - 1]))
    for corners in kept:
        if with_uv:
            out.write("f %s\n" % " ".join("%d/%d" % (new_index[int(c[0]) - 1], vt_map[c[1]]) for c in corners))
        else:
            out.write("f %s\n" % " ".join("%d" % new_index[int(c[0]) - 1] for c in corners))
    data = out.getvalue().encode()
    with open(dst, "wb") as fh:
        with gzip.GzipFile(filename="", mode="wb", fileobj=fh, compresslevel=9, mtime=0) as gz:
            gz.write(data)


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    src = sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "..", "..", "shared", "data", "ict-facekit")
    dst = sys.argv[2] if len(sys.argv) > 2 else os.path.join(here, "..", "tests", "data", "ict-face")
    os.makedirs(dst, exist_ok=True)
    neutral = os.path.join(src, "generic_neutral_mesh.obj.gz")
    keep = subset(neutral)
    convert(neutral, os.path.join(dst, "neutral.obj.gz"), True, keep)
    for s in SHAPES:
        convert(os.path.join(src, s + ".obj.gz"), os.path.join(dst, s + ".obj.gz"), False, keep)
    # Landmarks of the subset (new 0-based indices) for the fixture config.
    index = {old: new for new, old in enumerate(keep)}
    print("nose tip", index.get(4857), "kept", len(keep))
    shutil.copyfile(os.path.join(src, "LICENSE"), os.path.join(dst, "LICENSE"))


if __name__ == "__main__":
    main()
