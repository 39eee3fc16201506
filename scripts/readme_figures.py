#!/usr/bin/env python3
"""The README's rig sizes, measured: every figure between the README's
`<!-- figures:rig-sizes -->` and `<!-- /figures -->` markers is written by this script from
what the repo's commands produce (`pdeface rig` for each bundled model and the analytic head,
plain and meshopt, with and without normals; gzip -6 of the plain ict-hifi rig, which is what
GET /v1/rig sends to a client that accepts gzip; counts from the CLI's own report).
  scripts/readme_figures.py --write   measure and rewrite the block in README.md
  scripts/readme_figures.py --check   measure and fail (exit 1) when a quoted size is more
                                      than 5 % from the measure or a count differs (ctest docs.figures)
Environment: PDEFACE (the CLI), PDEFACE_MAKE_MODEL (writes the analytic head). Sizes are in
MB (10^6 bytes). Times are not measured here: the README quotes those from benchmark runs
(docs/BENCHMARKS.md, scripts/test.sh's stage report) and says which."""
import gzip
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
README = os.path.join(ROOT, "README.md")
BEGIN, END = "<!-- figures:rig-sizes -->", "<!-- /figures -->"
TOLERANCE = 0.05


def mb(n):
    v = n / 1e6
    return "%.1f MB" % v if v >= 10 else "%.2f MB" % v


def measure(tmp):
    cli = os.environ.get("PDEFACE", os.path.join(ROOT, "build", "cli", "pdeface"))
    make = os.environ.get("PDEFACE_MAKE_MODEL", os.path.join(ROOT, "build", "tests", "pdeface_make_test_model"))
    head = os.path.join(tmp, "analytic-head.pdef")
    subprocess.run([make, head], check=True, capture_output=True)
    models = [("ict-hifi", os.path.join(ROOT, "models", "ict-hifi.pdef")),
              ("ict-thesis", os.path.join(ROOT, "models", "ict-thesis.pdef")), ("analytic-head", head)]
    rows = []
    for name, path in models:
        sizes = {}
        counts = None
        for variant, args in [("plain", []), ("meshopt", ["--compression", "meshopt"]),
                              ("plain_nn", ["--no-normals"]), ("meshopt_nn", ["--compression", "meshopt", "--no-normals"])]:
            out = os.path.join(tmp, "%s-%s.glb" % (name, variant))
            p = subprocess.run([cli, "rig", "--model", path, *args, "--out", out], check=True, capture_output=True, text=True)
            m = re.search(r"\((\d+) bytes, (\d+) vertices, (\d+) targets\)", p.stderr)
            sizes[variant] = int(m.group(1))
            counts = (int(m.group(3)), int(m.group(2)))
            if name == "ict-hifi" and variant == "plain":
                with open(out, "rb") as f:
                    sizes["gzip"] = len(gzip.compress(f.read(), compresslevel=6, mtime=0))
        rows.append((name, counts, sizes))
    return rows


def block(rows):
    lines = ["  | model (targets, vertices) | plain | meshopt | plain, no normals | meshopt, no normals |",
             "  |---|---|---|---|---|"]
    gz = None
    for name, (targets, vertices), s in rows:
        lines.append("  | %s (%d, %s) | %s | %s (%.1fx) | %s | %s (%.1fx) |" % (
            name, targets, "{:,}".format(vertices), mb(s["plain"]), mb(s["meshopt"]), s["plain"] / s["meshopt"],
            mb(s["plain_nn"]), mb(s["meshopt_nn"]), s["plain_nn"] / s["meshopt_nn"]))
        if "gzip" in s:
            gz = (s["plain"], s["gzip"])
    lines.append("")
    lines.append("  (gzip -6 of the plain ict-hifi rig, what `GET /v1/rig` sends a client that accepts gzip: %s, %.1fx.)" %
                 (mb(gz[1]), gz[0] / gz[1]))
    return "\n".join(lines)


def quoted(text):
    """Sizes (MB), ratios (x) and counts in the README's block, in order."""
    return [(float(v.replace(",", "")), kind) for v, kind in
            re.findall(r"([0-9][0-9,]*\.?[0-9]*) ?(MB|x\b|(?=[,)]))", text)]


def main():
    mode = sys.argv[1] if len(sys.argv) > 1 else "--check"
    with open(README, encoding="utf-8") as f:
        readme = f.read()
    if BEGIN not in readme or END not in readme:
        print("readme_figures: the README has no %s ... %s block" % (BEGIN, END))
        return 1
    head, rest = readme.split(BEGIN, 1)
    current, tail = rest.split(END, 1)
    with tempfile.TemporaryDirectory() as tmp:
        fresh = block(measure(tmp))
    if mode == "--write":
        with open(README, "w", encoding="utf-8") as f:
            f.write(head + BEGIN + "\n" + fresh + "\n  " + END + tail)
        print(fresh)
        return 0
    have, want = quoted(current), quoted(fresh)
    bad = []
    if len(have) != len(want):
        bad.append("the README quotes %d figures, the measure has %d" % (len(have), len(want)))
    for (h, kind), (w, _) in zip(have, want):
        if kind == "MB" and abs(h - w) > TOLERANCE * w:
            bad.append("%s MB quoted, %s MB measured (%+.1f %%)" % (h, w, 100 * (h - w) / w))
        elif kind == "" and h != w:
            bad.append("count %d quoted, %d measured" % (h, w))
    print("measured:\n" + fresh)
    for b in bad:
        print("DRIFT " + b)
    print("readme_figures: %d figures, %d drifted (sizes within %d %%, counts exact; ratios follow the sizes)" %
          (len(want), len(bad), int(TOLERANCE * 100)))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
