#!/usr/bin/env python3
"""The README's sizes, measured. Two kinds of place in README.md are written by this script
from what the repo's commands produce:
- the rig-size table between `<!-- figures:rig-sizes -->` and `<!-- /figures -->`
  (`pdeface rig` for each bundled model and the analytic head, plain and meshopt, with and
  without normals; gzip -6 of the plain ict-hifi rig; counts from the CLI's own report);
- every figure followed by a marker `<!--fig:NAME-->`: the figure just before the marker is the
  measure NAME (see FIGURES below: a model file's bytes, the server's logged memory bound, a
  rig build's resident growth from bench/request_peaks.py, the fuzz corpora, node_modules).
  scripts/readme_figures.py --write   measure and rewrite both in README.md
  scripts/readme_figures.py --check   measure and fail (exit 1) when a quoted size is more
                                      than 5 % from the measure or a count differs (ctest docs.figures)
  scripts/readme_figures.py --list    print the markers and what each measures
Environment: PDEFACE (the CLI), PDEFACE_MAKE_MODEL (writes the analytic head), PDEFACE_SERVER
(the server binary). Sizes are in MB (10^6 bytes), kB, KB (10^3 bytes) or MiB as the README
quotes them. Times are not measured here: this machine is shared and noisy, so the README
quotes those from benchmark runs (docs/BENCHMARKS.md, scripts/test.sh's stage report) and
says which command and when."""
import gzip
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BUILD = os.path.join(ROOT, "build")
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


# ---- Single figures, each marked <!--fig:NAME--> right after it in the README ----------------

def server_binary():
    return os.environ.get("PDEFACE_SERVER", os.path.join(BUILD, "server", "pdeface-server"))


def memory_bound():
    """The bound the server logs at start-up with its defaults: (MiB, MB)."""
    p = subprocess.Popen([server_binary(), "--port", "0", "--web-root", ""], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True)
    try:
        for line in p.stderr:
            m = re.search(r"memory bound ([0-9.]+) MiB \(([0-9.]+) MB\)", line)
            if m:
                return float(m.group(1)), float(m.group(2))
            if "ready:" in line:
                break
    finally:
        p.terminate()
        p.wait()
    raise RuntimeError("the server logged no memory bound")


def request_growth_mib(target):
    """Resident growth of one request for TARGET on a fresh server (bench/request_peaks.py)."""
    out = subprocess.run([sys.executable, os.path.join(ROOT, "bench", "request_peaks.py"), "--server", server_binary(),
                          target], check=True, capture_output=True, text=True).stdout
    return float(re.search(r"growth +([0-9.]+) MiB", out).group(1))


def cli_output_bytes(command, name, *args):
    """Bytes of `pdeface COMMAND --model models/ict-hifi.pdef ARGS --out NAME`."""
    cli = os.environ.get("PDEFACE", os.path.join(ROOT, "build", "cli", "pdeface"))
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, name)
        subprocess.run([cli, command, "--model", os.path.join(ROOT, "models", "ict-hifi.pdef"), *args, "--out", out],
                       check=True, capture_output=True)
        return os.path.getsize(out)


def rig_bytes(*args):
    """Bytes of `pdeface rig --model models/ict-hifi.pdef ARGS` (every target, the default grid)."""
    return cli_output_bytes("rig", "rig.glb", *args)


def corpus(target):
    """(files, kB) of fuzz/corpus/TARGET."""
    d = os.path.join(ROOT, "fuzz", "corpus", target)
    sizes = [os.path.getsize(os.path.join(d, f)) for f in os.listdir(d) if os.path.isfile(os.path.join(d, f))]
    return len(sizes), sum(sizes) / 1e3


def tree_bytes(path):
    total = 0
    for dirpath, _, files in os.walk(path):
        for f in files:
            fp = os.path.join(dirpath, f)
            if not os.path.islink(fp):
                total += os.path.getsize(fp)
    return total


def pdef(name):
    return os.path.getsize(os.path.join(ROOT, "models", name + ".pdef"))


def avatar_file(name):
    return os.path.getsize(os.path.join(ROOT, "models", name + ".avatar"))


def synth_bytes(*args):
    """Bytes of `pdeface synth --model models/ict-hifi.pdef ARGS` (the CLI writes what the server sends)."""
    return cli_output_bytes("synth", "out.glb", *args)


# NAME -> (what it measures, the regex of its quoted form, measure -> [(value, kind)], format).
# kind "size" is checked within TOLERANCE, "count" exactly.
FIGURES = {
    "pdef-bytes:ict-hifi": ("models/ict-hifi.pdef's size", r"[0-9][0-9,]* B",
                            lambda: [(pdef("ict-hifi"), "count")], lambda v: "{:,} B".format(v[0])),
    "pdef-kb:ict-hifi": ("models/ict-hifi.pdef's size in KB", r"[0-9]+ KB",
                         lambda: [(pdef("ict-hifi") / 1e3, "size")], lambda v: "%d KB" % round(v[0])),
    "avatar-bytes:ict-hifi": ("models/ict-hifi.avatar's size", r"[0-9][0-9,]* B",
                              lambda: [(avatar_file("ict-hifi"), "count")], lambda v: "{:,} B".format(v[0])),
    "avatar-glb:ict-hifi": ("the happy avatar of ict-hifi as Draco glb (pdeface synth --part avatar)", r"[0-9][0-9,]* B",
                            lambda: [(synth_bytes("--part", "avatar", "--expression", "happy"), "size")],
                            lambda v: "{:,} B".format(v[0])),
    "avatar-plain-glb:ict-hifi": ("the happy avatar of ict-hifi as plain glb", r"[0-9][0-9,]* B",
                                  lambda: [(synth_bytes("--part", "avatar", "--expression", "happy", "--no-draco"),
                                            "size")], lambda v: "{:,} B".format(v[0])),
    "face-glb:ict-hifi": ("the happy face of ict-hifi as Draco glb (pdeface synth)", r"[0-9][0-9,]* B",
                          lambda: [(synth_bytes("--expression", "happy"), "size")], lambda v: "{:,} B".format(v[0])),
    "memory-bound": ("the server's logged memory bound for its defaults", r"[0-9.]+ MiB \([0-9.]+ MB\)",
                     lambda: [(x, "size") for x in memory_bound()], lambda v: "%.1f MiB (%.1f MB)" % (v[0], v[1])),
    "rig-build-mib": ("a default /v1/rig's resident growth (bench/request_peaks.py)", r"[0-9.]+ MiB",
                      lambda: [(request_growth_mib("/v1/rig"), "size")], lambda v: "%.1f MiB" % v[0]),
    "face-rig:ict-hifi": ("ict-hifi's rig of every target, plain glb (pdeface rig)", r"[0-9.]+ MB",
                          lambda: [(rig_bytes() / 1e6, "size")], lambda v: mb(v[0] * 1e6)),
    "avatar-rig:ict-hifi": ("ict-hifi's avatar rig of every target, plain glb (pdeface rig --part avatar)", r"[0-9.]+ MB",
                            lambda: [(rig_bytes("--part", "avatar") / 1e6, "size")], lambda v: mb(v[0] * 1e6)),
    "avatar-rig-meshopt:ict-hifi": ("the same with --compression meshopt", r"[0-9.]+ MB",
                                    lambda: [(rig_bytes("--part", "avatar", "--compression", "meshopt") / 1e6, "size")],
                                    lambda v: mb(v[0] * 1e6)),
    "avatar-rig-nn:ict-hifi": ("the same plain with --no-normals", r"[0-9.]+ MB",
                               lambda: [(rig_bytes("--part", "avatar", "--no-normals") / 1e6, "size")],
                               lambda v: mb(v[0] * 1e6)),
    "avatar-rig-build-mib": ("a default /v1/rig?part=avatar's resident growth (bench/request_peaks.py)", r"[0-9.]+ MiB",
                             lambda: [(request_growth_mib("/v1/rig?part=avatar"), "size")], lambda v: "%.1f MiB" % v[0]),
    "node-modules-mb": ("the root node_modules after npm ci", r"[0-9]+ MB",
                        lambda: [(tree_bytes(os.path.join(ROOT, "node_modules")) / 1e6, "size")],
                        lambda v: "%d MB" % round(v[0])),
}
for _t in ("model_pdef", "model_json", "avatar", "obj", "request"):
    FIGURES["corpus:" + _t] = ("fuzz/corpus/%s: files and kB" % _t, r"[0-9][0-9,]* files, [0-9]+ kB",
                               (lambda t: lambda: [(corpus(t)[0], "count"), (corpus(t)[1], "size")])(_t),
                               lambda v: "{:,} files, {:d} kB".format(v[0], round(v[1])))
MARKER = re.compile(r"<!--fig:([a-z0-9_:.-]+)-->")


def numbers(text):
    return [float(x.replace(",", "")) for x in re.findall(r"[0-9][0-9,]*\.?[0-9]*", text)]


def single_figures(readme, write):
    """Checks (or rewrites) every marked figure; returns (readme, problems, count)."""
    out, bad, at, count = [], [], 0, 0
    for m in MARKER.finditer(readme):
        name = m.group(1)
        if name not in FIGURES:
            bad.append("unknown figure marker %s" % name)
            continue
        what, pattern, measure_fn, fmt = FIGURES[name]
        # The quoted figure: the last match of its form within 80 characters before the marker.
        window_start = max(at, m.start() - 80)
        found = list(re.finditer(pattern, readme[window_start:m.start()]))
        if not found:
            bad.append("%s: no figure of the form %r before its marker" % (name, pattern))
            continue
        q = found[-1]
        qs, qe = window_start + q.start(), window_start + q.end()
        values = measure_fn()
        fresh = fmt([v for v, _ in values])
        count += 1
        if write:
            out.append(readme[at:qs] + fresh)
            at = qe
            continue
        have = numbers(q.group(0))
        if len(have) != len(values):
            bad.append("%s: %r quoted, %r measured" % (name, q.group(0), fresh))
            continue
        for h, (w, kind) in zip(have, values):
            if (kind == "count" and h != w) or (kind == "size" and abs(h - w) > TOLERANCE * w):
                bad.append("%s (%s): %r quoted, %r measured" % (name, what, q.group(0), fresh))
                break
        print("%-22s %-24s measured %s" % (name, q.group(0), fresh))
    if write:
        out.append(readme[at:])
        readme = "".join(out)
    return readme, bad, count


def main():
    mode = sys.argv[1] if len(sys.argv) > 1 else "--check"
    if mode == "--list":
        for name, (what, *_rest) in FIGURES.items():
            print("<!--fig:%s-->  %s" % (name, what))
        return 0
    with open(README, encoding="utf-8") as f:
        readme = f.read()
    if BEGIN not in readme or END not in readme:
        print("readme_figures: the README has no %s ... %s block" % (BEGIN, END))
        return 1
    readme, single_bad, singles = single_figures(readme, mode == "--write")
    head, rest = readme.split(BEGIN, 1)
    current, tail = rest.split(END, 1)
    with tempfile.TemporaryDirectory() as tmp:
        fresh = block(measure(tmp))
    if mode == "--write":
        with open(README, "w", encoding="utf-8") as f:
            f.write(head + BEGIN + "\n" + fresh + "\n  " + END + tail)
        print(fresh)
        print("readme_figures: wrote the rig table and %d marked figures" % singles)
        return 1 if single_bad else 0
    have, want = quoted(current), quoted(fresh)
    bad = list(single_bad)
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
    print("readme_figures: %d figures in the rig table and %d marked ones, %d drifted (sizes within %d %%, counts "
          "exact; ratios follow the sizes)" % (len(want), singles, len(bad), int(TOLERANCE * 100)))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
