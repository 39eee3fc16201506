#!/usr/bin/env python3
# A small copy of a MakeHuman fit config for the fits the tests run (makehuman_fit_test.sh,
# people_fit_test.sh): only the AUs given and the name table's shapes that use them, 37 samples
# a curve, smoothing 0.1, report mesh 8 x 65, cut planes on the neutral only, no goals or miss
# notes.
# usage: ci_config.py SOURCE OUT ID AUS EXPRESSIONS TRUTH [LOW_OUT]
#   AUS: comma-separated AU names; EXPRESSIONS, TRUTH: report.expressions and
#   report.expression_truth as JSON; LOW_OUT: the same config with the bottom curve 40 mm below
#   its chin landmark, off the face.
import json
import sys

source, out, ident, aus, expressions, truth = sys.argv[1:7]
c = json.load(open(source))
c["id"] = ident
c["aus"] = {k: c["aus"][k] for k in aus.split(",")}
names = {s: {d: w for d, w in t.items() if d in c["aus"]} for s, t in c["arkit_names"].items()}
c["arkit_names"] = {s: t for s, t in names.items() if t}
c["curves"]["samples"] = 37
c["smoothing"] = 0.1
r = c["report"]
r["u_per_patch"], r["v_samples"] = 8, 65
r["expressions"] = json.loads(expressions)
r["expression_truth"] = json.loads(truth)
r["cut_plane_subjects"] = ["neutral"]
r.pop("goals", None)
r.pop("miss_notes", None)
json.dump(c, open(out, "w"), indent=1)
if len(sys.argv) > 7:
    c["curves"]["bottom"]["offset"] = -0.04
    json.dump(c, open(sys.argv[7], "w"), indent=1)
