#!/usr/bin/env python3
"""Per person and spread of the report figures bench/people.sh fits (one report.json each).

usage: people.py WORK FIRST_SEED N
Columns (mm unless stated): neutral RMS source->PDE over the whole inner face (every inner-face
vertex, occluded too), split into the vertices a front ray sees and the occluded ones (nostril
interiors, the lips' inner surface: a sheet seen from the front cannot reach them), and
PDE->source; normal error median / p95 (deg); AU26 at weight 1,
the PDE->source max against the goal (3 mm) and where it is (model frame: x right, y up
from the nose tip); folded triangles (worst subject); model bytes.
A person whose fit failed is listed with the error's last line.
"""
import json
import os
import statistics
import sys

work, first, n = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
cols = ["inner_s2p", "visible", "occluded", "inner_p2s", "nerr_med", "nerr_p95", "au26_max", "folds", "bytes"]
goal = {"inner_s2p": 0.5, "au26_max": 3.0, "folds": 0}
rows, failed = [], []
for seed in range(first, first + n):
    d = os.path.join(work, "seed-%d" % seed)
    path = os.path.join(d, "report", "report.json")
    if not os.path.exists(path):
        err = ""
        for name in ("fit.err", "report.err"):
            p = os.path.join(d, name)
            if os.path.exists(p) and open(p).read().strip():
                err = open(p).read().strip().splitlines()[-1]
        failed.append((seed, err))
        continue
    j = json.load(open(path))
    au26 = [a for a in j["action_units"] if a["name"] == "AU26"][0]
    mods = json.load(open(os.path.join(d, "person.json")))["modifiers"]
    rows.append({
        "seed": seed,
        "inner_s2p": j["inner_face"]["source_to_pde_all"]["rms_mm"],
        "visible": j["inner_face"]["source_to_pde_visible"]["rms_mm"],
        "occluded": j["inner_face"]["source_to_pde_occluded"]["rms_mm"],
        "occluded_n": j["inner_face"]["occluded"],
        "inner_p2s": j["inner_face"]["pde_to_source_all"]["rms_mm"],
        "au26_at": au26["pde_to_source_all"]["max_at_mm"],
        "nerr_med": j["normal_error"]["median"],
        "nerr_p95": j["normal_error"]["p95"],
        "au26_max": au26["pde_to_source_all"]["max_mm"],
        "folds": j["folded_triangles"]["worst"],
        "folds_at": j["folded_triangles"]["worst_subject"],
        "bytes": j["model"]["file_bytes"],
        "mods": len(mods),
    })
print("people fitted: %d of %d (seeds %d-%d)" % (len(rows), n, first, first + n - 1))
frozen = []
for seed in range(first, first + n):
    p = os.path.join(work, "seed-%d" % seed, "frozen.err")
    if os.path.exists(p) and open(p).read().strip():
        frozen.append((seed, open(p).read().strip().splitlines()[-1]))
if os.path.exists(os.path.join(work, "frozen.config.json")):
    print("the same config with its layout frozen in the base mesh's metres: %d of %d fit" % (n - len(frozen), n))
    for seed, err in frozen:
        print("  %d: %s" % (seed, err[:160]))
print("%6s %9s %7s %13s %9s %8s %8s %8s %-20s %5s %6s  %s" % (
    "seed", "inner s2p", "visible", "occluded (n)", "inner p2s", "nerr med", "nerr p95", "AU26 max", "AU26 max at (mm)",
    "folds", "bytes", "worst fold"))
for r in rows:
    at = "(%.0f, %.0f, %.0f)" % tuple(r["au26_at"])
    print("%6d %9.3f %7.3f %7.3f (%3d) %9.3f %8.2f %8.2f %8.2f %-20s %5d %6d  %s" % (
        r["seed"], r["inner_s2p"], r["visible"], r["occluded"], r["occluded_n"], r["inner_p2s"], r["nerr_med"],
        r["nerr_p95"], r["au26_max"], at, r["folds"], r["bytes"], r["folds_at"]))
for seed, err in failed:
    print("%6d failed: %s" % (seed, err))
if rows:
    print("spread   min / median / max")
    for c in cols:
        v = [r[c] for r in rows]
        print("  %-10s %9.3f %9.3f %9.3f" % (c, min(v), statistics.median(v), max(v)))
    print("goals (every person): inner-face RMS <= 0.5 mm, AU26 PDE->source max <= 3 mm, zero folds")
    for c, g in goal.items():
        met = sum(1 for r in rows if r[c] <= g)
        worst = max(r[c] for r in rows)
        print("  %-10s met by %d of %d; worst %.3f (goal %g, missed by %.3f)" % (c, met, len(rows), worst, g, max(0, worst - g)))
