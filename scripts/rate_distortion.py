#!/usr/bin/env python3
"""Rate-distortion sweep of ict-hifi: what each byte of the model buys.

Fits ict-hifi's config at several budgets (curve count, N, samples per curve, descriptor
quantum and threshold changed from models/ict-hifi.config.json, nothing else), reports each
with `pdeface report`, and prints one table: bytes, normal error (median / p95, visible and
more than 3 mm from the openings' rims, deg), both-way neutral RMS (source -> PDE over the
covered vertices / PDE -> source over every PDE vertex, mm), the worst one-ring roughness
ratio and the worst smooth-skin roughness ratio (fit/bands.h), the worst AU's PDE -> source
max (mm), the blink gap when the report measures one, and the worst folded-triangle count.

usage: scripts/rate_distortion.py [--pdeface build/cli/pdeface] [--work build/rate-distortion]
                                  [--only NAME,...] [--jobs 1] [--write]
  --write: replaces the tables between the markers in models/README.md (rows this run did not
  measure are kept as they stand there) and writes the plot models/rate-distortion.svg (of the
  budgets this run measured). A variant whose report.json exists for the same fit settings
  is not refitted (delete --work to start over). Every variant starts from DEFAULTS (the
  settings of the bundled ict-hifi) on models/ict-hifi.config.json.
"""
import argparse
import concurrent.futures
import copy
import hashlib
import json
import os
import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
BASE = ROOT / "models" / "ict-hifi.config.json"

# name -> (what, overrides of the config: dotted keys). Openings sit on the shared curve
# (a multiple of 3) nearest the same height when the curve count changes.
def at(modes, samples, quantum, threshold, **more):
    """A budget: N, samples per curve, descriptor step and row threshold (mm), and further keys."""
    return {"modes": modes, "curves.samples": samples, "descriptor_quantum_mm": quantum,
            "descriptor_threshold_mm": threshold, **{k.replace("__", "."): v for k, v in more.items()}}


VARIANTS = [
    ("n6", "46 curves, N 6, 31 samples, steps 0.4 mm, rows > 0.8 mm", at(6, 31, 0.4, 0.8)),
    ("n8", "46 curves, N 8, 41 samples, steps 0.3 mm, rows > 0.6 mm", at(8, 41, 0.3, 0.6)),
    ("n12", "46 curves, N 12, 61 samples, steps 0.2 mm, rows > 0.6 mm (ict-hifi before)", at(12, 61, 0.2, 0.6)),
    ("n16", "46 curves, N 16, 81 samples, steps 0.2 mm, rows > 0.3 mm", at(16, 81, 0.2, 0.3)),
    ("n24", "46 curves, N 24, 121 samples, steps 0.2 mm, rows > 0.6 mm", at(24, 121, 0.2, 0.6)),
    ("n24q1", "46 curves, N 24, 121 samples, steps 0.1 mm, rows > 0.2 mm (the sweep's choice)", {}),
    ("n32q1", "46 curves, N 32, 161 samples, steps 0.1 mm, rows > 0.2 mm", at(32, 161, 0.1, 0.2)),
    ("n32q05", "46 curves, N 32, 161 samples, steps 0.05 mm, rows > 0.1 mm", at(32, 161, 0.05, 0.1)),
    ("c61n24", "61 curves, N 24, 121 samples, steps 0.1 mm, rows > 0.2 mm", at(24, 121, 0.1, 0.2, curves__count=61)),
]
N24 = at(24, 121, 0.2, 0.6)
# One change at a time from N 24 at 0.2 mm steps, rows > 0.6 mm (the second table): what the
# bands answer to.
STEPS = [
    ("n24smooth", "N 24: descriptor rounding smooth", {**N24, "descriptor_rounding": "smooth"}),
    ("n24q1smooth", "N 24: steps 0.1 mm, rows > 0.2 mm, rounding smooth",
     {**N24, "descriptor_quantum_mm": 0.1, "descriptor_threshold_mm": 0.2, "descriptor_rounding": "smooth"}),
    ("n24nq", "N 24: neutral unrounded (quantum_mm 0)", {**N24, "quantum_mm": 0}),
    ("n24f1e6", "N 24: fairness 1e-6", {**N24, "surface_fairness_weight": 1e-6}),
    ("n24f3e6", "N 24: fairness 3e-6", {**N24, "surface_fairness_weight": 3e-6}),
    ("n24q1cw", "N 24: steps 0.1 mm, rows > 0.2 mm, curve weight 0.01",
     {**N24, "descriptor_quantum_mm": 0.1, "descriptor_threshold_mm": 0.2, "surface_curve_weight": 0.01}),
    ("n24q1f1e6", "N 24: steps 0.1 mm, rows > 0.2 mm, fairness 1e-6",
     {**N24, "descriptor_quantum_mm": 0.1, "descriptor_threshold_mm": 0.2, "surface_fairness_weight": 1e-6}),
]
# One change at a time from the sweep's choice, N 24 at 0.1 mm steps, rows > 0.2 mm (the third
# table): the bands' remedies; the bundled ict-hifi is the last combination.
HIFI = {"descriptor_modes": 16, "surface_weld_weight": 10.0, "surface_across_fairness_weight": 1e-5}
BUNDLED = [
    ("b_seam01", "+ seam weight 0.1 (0.01)", {"surface_seam_weight": 0.1}),
    ("b_seam1", "+ seam weight 1", {"surface_seam_weight": 1.0}),
    ("b_smooth", "+ rounding smooth, rows > 0.05 mm", {"descriptor_rounding": "smooth", "descriptor_threshold_mm": 0.05}),
    ("b_weld10", "+ weld weight 10 (1)", {"surface_weld_weight": 10.0}),
    ("b_weld100", "+ weld weight 100", {"surface_weld_weight": 100.0}),
    ("b_f1e6", "+ fairness 1e-6", {"surface_fairness_weight": 1e-6}),
    ("b_a05", "+ smoothing a 0.05 (0.1, the smallest candidate)", {"smoothing": 0.05}),
    ("b_dm16", "+ descriptors' modes 0-16 (the neutral's 0-24)", {"descriptor_modes": 16}),
    ("b_dm12", "+ descriptors' modes 0-12", {"descriptor_modes": 12}),
    ("b_dm16w10", "+ descriptors' modes 0-16, weld weight 10", {"descriptor_modes": 16, "surface_weld_weight": 10.0}),
    ("b_ac1e5", "+ fairness across 1e-5", {"surface_across_fairness_weight": 1e-5}),
    ("b_ac1e4", "+ fairness across 1e-4", {"surface_across_fairness_weight": 1e-4}),
    ("b_dm16w10ac1e5", "+ descriptors' modes 0-16, weld weight 10, fairness across 1e-5 (ict-hifi before)",
     {"descriptor_modes": 16, "surface_weld_weight": 10.0, "surface_across_fairness_weight": 1e-5}),
    ("b_n3t01", "+ those three, fit along the normals: 3 rounds, tangential weight 0.1 (ict-hifi)",
     {**HIFI, "surface_normal_rounds": 3, "surface_tangential_weight": 0.1}),
    ("b_n3t03", "+ those three, fit along the normals: 3 rounds, tangential weight 0.3",
     {**HIFI, "surface_normal_rounds": 3, "surface_tangential_weight": 0.3}),
    ("b_n1t03", "+ those three, fit along the normals: 1 round, tangential weight 0.3",
     {**HIFI, "surface_normal_rounds": 1, "surface_tangential_weight": 0.3}),
    ("b_n1t06", "+ those three, fit along the normals: 1 round, tangential weight 0.6",
     {**HIFI, "surface_normal_rounds": 1, "surface_tangential_weight": 0.6}),
    ("b_n3q025", "+ those three, along the normals (3, 0.1), descriptor steps 0.025 mm, rows > 0.05 mm",
     {**HIFI, "surface_normal_rounds": 3, "surface_tangential_weight": 0.1, "descriptor_quantum_mm": 0.025,
      "descriptor_threshold_mm": 0.05}),
    ("b_n3m", "+ those three, along the normals (3, 0.1), AUs as the neutral plus the scan's motion",
     {**HIFI, "surface_normal_rounds": 3, "surface_tangential_weight": 0.1, "surface_au_motion": True}),
    ("b_n3sf3e11", "+ those three, along the normals (3, 0.1), smooth-skin fairness 3e-11",
     {**HIFI, "surface_normal_rounds": 3, "surface_tangential_weight": 0.1, "surface_smooth_fairness_weight": 3e-11}),
    ("b_n3sf1e10", "+ those three, along the normals (3, 0.1), smooth-skin fairness 1e-10",
     {**HIFI, "surface_normal_rounds": 3, "surface_tangential_weight": 0.1, "surface_smooth_fairness_weight": 1e-10}),
    ("b_rb1", "+ those three, robust fit (Huber) at 1 mm",
     {**HIFI, "surface_robust_mm": 1.0}),
    ("b_spline", "+ those three, surface form spline",
     {**HIFI, "surface_form": "spline"}),
    ("b_splinef3e6", "+ those three, surface form spline, fairness down 3e-6",
     {**HIFI, "surface_form": "spline", "surface_fairness_weight": 3e-6}),
    ("b_dm16w10ac1e4", "+ descriptors' modes 0-16, weld weight 10, fairness across 1e-4",
     {"descriptor_modes": 16, "surface_weld_weight": 10.0, "surface_across_fairness_weight": 1e-4}),
    ("b_dm16w10ac1e3", "+ descriptors' modes 0-16, weld weight 10, fairness across 1e-3",
     {"descriptor_modes": 16, "surface_weld_weight": 10.0, "surface_across_fairness_weight": 1e-3}),
    ("b_bf1e6", "+ descriptors' modes 0-16, weld weight 10, fairness across 1e-5, fairness down 1e-6",
     {"descriptor_modes": 16, "surface_weld_weight": 10.0, "surface_across_fairness_weight": 1e-5,
      "surface_fairness_weight": 1e-6}),
    ("b_bw30", "+ descriptors' modes 0-16, weld weight 30, fairness across 1e-5",
     {"descriptor_modes": 16, "surface_weld_weight": 30.0, "surface_across_fairness_weight": 1e-5}),
    ("b_bf5e7", "+ descriptors' modes 0-16, weld weight 10, fairness across 1e-5, fairness down 5e-7",
     {"descriptor_modes": 16, "surface_weld_weight": 10.0, "surface_across_fairness_weight": 1e-5,
      "surface_fairness_weight": 5e-7}),
    ("b_bf1e6dm12", "+ descriptors' modes 0-12, weld weight 10, fairness across 1e-5, fairness down 1e-6",
     {"descriptor_modes": 12, "surface_weld_weight": 10.0, "surface_across_fairness_weight": 1e-5,
      "surface_fairness_weight": 1e-6}),
    ("b_df3e6", "+ AUs fitted as changes, their fairness 3e-6", {"surface_descriptor_fairness_weight": 3e-6}),
    ("b_df1e5", "+ AUs fitted as changes, their fairness 1e-5", {"surface_descriptor_fairness_weight": 1e-5}),
    ("b_df0", "+ AUs fitted as changes, their fairness 3e-7 (the neutral's)", {"surface_descriptor_fairness_weight": 3e-7}),
]


# The settings every variant starts from (the sweep's choice; ict-hifi adds descriptor modes
# 0-16, weld weight 10 and fairness across 1e-5), so that a variant's fit does not change when
# models/ict-hifi.config.json does.
DEFAULTS = {"modes": 24, "curves.samples": 121, "descriptor_quantum_mm": 0.1, "descriptor_threshold_mm": 0.2,
            "surface_fairness_weight": 3e-7, "curves.count": 46, "surface_seam_weight": 0.01, "surface_weld_weight": 1.0,
            "descriptor_modes": None, "surface_across_fairness_weight": None, "surface_normal_rounds": None,
            "surface_tangential_weight": None}  # None: the key left out


def fit_digest(config):
    """The digest of what the fit and the measured figures depend on (not the name, goals, notes)."""
    c = {k: v for k, v in config.items() if k not in ("name", "report")}
    return hashlib.sha256(json.dumps(c, sort_keys=True).encode()).hexdigest()


def variant_config(overrides):
    overrides = {**DEFAULTS, **overrides}
    c = json.loads(BASE.read_text())
    c["data_dir"] = str((BASE.parent / c["data_dir"]).resolve())
    old_count = c["curves"]["count"]
    for key, value in overrides.items():
        node = c
        parts = key.split(".")
        for p in parts[:-1]:
            node = node[p]
        if value is None:
            node.pop(parts[-1], None)
        else:
            node[parts[-1]] = value
    new_count = c["curves"]["count"]
    if new_count != old_count:
        for o in c["curves"]["openings"]:
            o["curve"] = 3 * round(o["curve"] * (new_count - 1) / (old_count - 1) / 3)  # a shared curve
    return c


def run_variant(pdeface, work, name, overrides):
    out = work / name
    out.mkdir(parents=True, exist_ok=True)
    config = variant_config(overrides)
    text = json.dumps(config, indent=2) + "\n"
    digest = fit_digest(config)
    report = out / "report" / "report.json"
    stamp = out / "config.sha256"
    if report.exists() and stamp.exists() and stamp.read_text().strip() == digest:
        return name, json.loads(report.read_text())
    (out / "config.json").write_text(text)
    model = out / "model.pdef"
    nice = ["nice", "-n", "10"]
    subprocess.run(nice + [pdeface, "fit", "--config", str(out / "config.json"), "--out", str(model)],
                   check=True, stdout=subprocess.DEVNULL)
    subprocess.run(nice + [pdeface, "report", "--quiet", "--config", str(out / "config.json"), "--model", str(model),
                           "--out", str(out / "report")], check=True, stdout=subprocess.DEVNULL)
    stamp.write_text(digest + "\n")
    return name, json.loads(report.read_text())


def goal(j, key):
    for g in j.get("goals", []):
        if g["key"] == key:
            return g["value"]
    return None


def row(name, what, j):
    away = j["normal_error"]["away_from_rims"]
    bands = j.get("bands", {})
    blink = goal(j, "blink_gap_mm")
    return {
        "name": name, "what": what, "bytes": j["model"]["file_bytes"],
        "normal_median": away["median"], "normal_p95": away["p95"],
        "rms_s2p": j["neutral"]["source_to_pde"]["rms_mm"],
        "rms_p2s": j["inner_face"]["pde_to_source_all"]["rms_mm"],
        "pde_max": j["inner_face"]["pde_to_source_all"]["max_mm"],
        "au_max": goal(j, "au_pde_to_source_max_mm"),
        "one_ring": bands.get("worst_one_ring_ratio"), "one_ring_pose": bands.get("worst_one_ring_pose", "-"),
        "skin_rest": bands.get("neutral_smooth_skin", {}).get("ratio"),
        "skin": bands.get("worst_smooth_skin_ratio"), "skin_pose": bands.get("worst_smooth_skin_pose", "-"),
        "weld_p95": j.get("weld_creases", {}).get("p95"),
        "motion": j["motion_summary"]["median_of_au_medians"],
        "blink": blink, "folds": j["folded_triangles"]["worst"],
    }


def f(x, d=2):
    return "-" if x is None else f"{x:.{d}f}"


def table(rows, kept=()):
    out = ["| budget | bytes | normal error med / p95 (deg) | RMS both ways (mm) | PDE -> scan max neutral / worst AU (mm) "
           "| one-ring ratio (worst pose) | smooth skin rest / worst (pose) | weld p95 (deg) | motion | blink gap (mm) "
           "| folds |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    lines = list(kept)
    for r in rows:
        lines.append((r["bytes"], f"| {r['what']} | {r['bytes']:,} | {f(r['normal_median'])} / {f(r['normal_p95'])} | "
                      f"{f(r['rms_s2p'], 3)} / {f(r['rms_p2s'], 3)} | {f(r['pde_max'])} / {f(r['au_max'])} | "
                      f"{f(r['one_ring'])} ({r['one_ring_pose']}) | {f(r['skin_rest'])} / {f(r['skin'])} ({r['skin_pose']}) | "
                      f"{f(r['weld_p95'])} | {f(r['motion'], 3)} | {f(r['blink'])} | {r['folds']} |"))
    out += [line for _, line in sorted(lines, key=lambda x: x[0])]
    return "\n".join(out)


def svg(rows):
    """Two panels over bytes (KB): normal error median and p95 (deg); the band ratios."""
    rows = sorted(rows, key=lambda r: r["bytes"])
    w, h, pad = 360, 260, 50
    xmax = max(64, max(r["bytes"] for r in rows) / 1024 * 1.05)
    panels = [("normal error away from rims (deg)", [("median", "normal_median", "#1f77b4"), ("p95 / 10", "normal_p95", "#d62728")], 10),
              ("band ratios (goal lines 1.05 and 1.2)", [("one-ring", "one_ring", "#2ca02c"), ("smooth skin worst", "skin", "#9467bd"),
                                                         ("smooth skin rest", "skin_rest", "#ff7f0e")], None)]
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{2 * w}" height="{h}" font-family="sans-serif" font-size="11">',
             '<rect width="100%" height="100%" fill="white"/>']
    for k, (title, series, _) in enumerate(panels):
        x0 = k * w
        vals = []
        for label, key, _c in series:
            for r in rows:
                v = r[key]
                if v is not None:
                    vals.append(v / 10 if label.endswith("/ 10") else v)
        ymax = max(vals + [1.3 if k else 10]) * 1.1
        ymin = 0 if k == 0 else min(vals + [0.9]) * 0.95
        sx = lambda kb: x0 + pad + (w - 1.5 * pad) * kb / xmax
        sy = lambda v: h - pad + (-(h - 1.6 * pad)) * (v - ymin) / (ymax - ymin)
        parts.append(f'<text x="{x0 + pad}" y="16">{title}</text>')
        parts.append(f'<line x1="{sx(0)}" y1="{sy(ymin)}" x2="{sx(xmax)}" y2="{sy(ymin)}" stroke="black"/>')
        parts.append(f'<line x1="{sx(0)}" y1="{sy(ymin)}" x2="{sx(0)}" y2="{sy(ymax)}" stroke="black"/>')
        for kb in range(0, int(xmax) + 1, 16):
            parts.append(f'<text x="{sx(kb) - 6}" y="{h - pad + 14}">{kb}</text>')
        parts.append(f'<text x="{x0 + w / 2 - 20}" y="{h - 12}">model KB</text>')
        steps = 5
        for i in range(steps + 1):
            v = ymin + (ymax - ymin) * i / steps
            parts.append(f'<text x="{x0 + 8}" y="{sy(v) + 4}">{v:.2f}</text>')
        if k == 0:
            for g, c in ((3, "#1f77b4"), (1.2, "#d62728")):
                parts.append(f'<line x1="{sx(0)}" y1="{sy(g)}" x2="{sx(xmax)}" y2="{sy(g)}" stroke="{c}" stroke-dasharray="4 3"/>')
        else:
            for g in (1.05, 1.2):
                parts.append(f'<line x1="{sx(0)}" y1="{sy(g)}" x2="{sx(xmax)}" y2="{sy(g)}" stroke="grey" stroke-dasharray="4 3"/>')
        for n, (label, key, c) in enumerate(series):
            pts = [(r["bytes"] / 1024, r[key] / 10 if label.endswith("/ 10") else r[key]) for r in rows if r[key] is not None]
            if pts:
                parts.append('<polyline fill="none" stroke="%s" points="%s"/>' % (c, " ".join(f"{sx(a):.1f},{sy(b):.1f}" for a, b in pts)))
                for a, b in pts:
                    parts.append(f'<circle cx="{sx(a):.1f}" cy="{sy(b):.1f}" r="3" fill="{c}"/>')
            parts.append(f'<text x="{x0 + w - 130}" y="{34 + 14 * n}" fill="{c}">{label}</text>')
    parts.append("</svg>")
    return "\n".join(parts) + "\n"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pdeface", default=str(ROOT / "build" / "cli" / "pdeface"))
    ap.add_argument("--work", default=str(ROOT / "build" / "rate-distortion"))
    ap.add_argument("--only", default="")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--write", action="store_true")
    args = ap.parse_args()
    work = pathlib.Path(args.work)
    group = {n: "budget" for n, _, _ in VARIANTS}
    group.update({n: "step" for n, _, _ in STEPS})
    group.update({n: "bundled" for n, _, _ in BUNDLED})
    chosen = [v for v in VARIANTS + STEPS + BUNDLED if not args.only or v[0] in args.only.split(",")]
    rows = []
    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        futures = {pool.submit(run_variant, args.pdeface, work, n, o): (n, w) for n, w, o in chosen}
        for fut in concurrent.futures.as_completed(futures):
            n, w = futures[fut]
            try:
                _, j = fut.result()
            except subprocess.CalledProcessError as e:
                print(f"{n}: failed ({e})", file=sys.stderr)
                continue
            rows.append(row(n, w, j))
            print(f"{n}: done", file=sys.stderr)
    readme = ROOT / "models" / "README.md"
    text = readme.read_text()
    begin, end = "<!-- rate-distortion table: scripts/rate_distortion.py --write -->", "<!-- end rate-distortion table -->"
    old = re.search(re.escape(begin) + "(.*?)" + re.escape(end), text, flags=re.S)
    kept = kept_rows(old.group(1) if old else "", rows)
    by_group = {g: [r for r in rows if group[r["name"]] == g] for g in ("budget", "step", "bundled")}
    t = (table(by_group["budget"], kept[0]) +
         "\n\nOne change at a time from N 24, 121 samples, steps 0.2 mm, rows > 0.6 mm:\n\n" +
         table(by_group["step"], kept[1]) +
         "\n\nOne change at a time from the sweep's choice (N 24, steps 0.1 mm, rows > 0.2 mm), and the bundled combination:\n\n" +
         table(by_group["bundled"], kept[2]))
    print(t)
    if args.write:
        block = f"{begin}\n{t}\n{end}"
        if old:
            text = text[:old.start()] + block + text[old.end():]
        else:
            text += "\n" + block + "\n"
        readme.write_text(text)
        (ROOT / "models" / "rate-distortion.svg").write_text(svg(by_group["budget"] + [parsed(line) for _, line in kept[0]]))


def parsed(line):
    """The plotted figures of a README table row."""
    cells = [c.strip() for c in line.strip("|").split("|")]
    num = lambda t: None if t.strip() in ("-", "") else float(t.split("(")[0])
    med, p95 = cells[2].split("/")
    rest, worst = cells[6].split("/")
    return {"bytes": int(cells[1].replace(",", "")), "normal_median": num(med), "normal_p95": num(p95),
            "one_ring": num(cells[5]), "skin_rest": num(rest), "skin": num(worst)}


def kept_rows(block, rows):
    """The rows of README's tables (per table, as text with their bytes) that this run did not
    measure (by their first cell), so that --only refreshes some rows and keeps the others."""
    measured = {r["what"] for r in rows}
    tables, current = [], None
    for line in block.splitlines():
        if line.startswith("| budget |"):
            current = []
            tables.append(current)
        elif line.startswith("|---") or not line.startswith("| ") or current is None:
            continue
        else:
            cells = [c.strip() for c in line.strip("|").split("|")]
            if cells[0] not in measured:
                current.append((int(cells[1].replace(",", "")), line))
    while len(tables) < 3:
        tables.append([])
    return tables


if __name__ == "__main__":
    main()
