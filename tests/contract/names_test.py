"""Names in, names out: for every route that takes names (/v1/face, /v1/synthesize, /v1/rig,
/v1/animate, the CLI's rig and animate) and both name sets (facs, arkit), the real server and
CLI give back as morph targets exactly the names asked for, and a name the model lacks is
handled by the one policy on every route: skipped and listed (X-Skipped-Aus,
mesh.extras.pdeface.skipped, the CLI's notes), never an error; a name that is no name (AU99)
is the same error everywhere.
usage: PDEFACE_SERVER=... PDEFACE=build/cli/pdeface python3 tests/contract/names_test.py OUT_DIR"""
import json
import os
import subprocess
import sys
import urllib.parse

import harness

checks = harness.Checks("names")
PDEFACE = os.environ["PDEFACE"]
OUT = sys.argv[1] if len(sys.argv) > 1 else "names-out"
MODEL_FILE = os.path.join(harness.ROOT, "models", "ict-hifi.pdef")
MH_FILE = os.path.join(harness.ROOT, "models", "makehuman-facs.pdef")
RES = {"u_per_patch": 3, "v_samples": 13}  # small grids: names are what is tested
RES_Q = "&u_per_patch=3&v_samples=13"
CLI_RES = ["--u-per-patch", "3", "--v-samples", "13"]
# ARKit-52 in Apple's order, and what Live Link Face sends beside them.
ARKIT = ("eyeBlinkLeft eyeLookDownLeft eyeLookInLeft eyeLookOutLeft eyeLookUpLeft eyeSquintLeft eyeWideLeft "
         "eyeBlinkRight eyeLookDownRight eyeLookInRight eyeLookOutRight eyeLookUpRight eyeSquintRight eyeWideRight "
         "jawForward jawLeft jawRight jawOpen mouthClose mouthFunnel mouthPucker mouthLeft mouthRight mouthSmileLeft "
         "mouthSmileRight mouthFrownLeft mouthFrownRight mouthDimpleLeft mouthDimpleRight mouthStretchLeft "
         "mouthStretchRight mouthRollLower mouthRollUpper mouthShrugLower mouthShrugUpper mouthPressLeft "
         "mouthPressRight mouthLowerDownLeft mouthLowerDownRight mouthUpperUpLeft mouthUpperUpRight browDownLeft "
         "browDownRight browInnerUp browOuterUpLeft browOuterUpRight cheekPuff cheekSquintLeft cheekSquintRight "
         "noseSneerLeft noseSneerRight tongueOut").split()
LIVE_LINK = "HeadYaw HeadPitch HeadRoll LeftEyeYaw LeftEyePitch LeftEyeRoll RightEyeYaw RightEyePitch RightEyeRoll".split()


def skipped_header(r):
    v = r.header("X-Skipped-Aus")
    return [] if not v else v.split(",")


def targets(data):
    g = harness.glb_json(data)
    mesh = g["meshes"][0]
    return mesh["extras"]["targetNames"], mesh["extras"]["pdeface"], g


def cli(args, out):
    p = subprocess.run([PDEFACE, *args, "--model", MODEL_FILE, *CLI_RES, "--out", out], capture_output=True, text=True)
    notes = [l.split("has no ")[1].split(";")[0] for l in p.stderr.splitlines() if "note: the model has no" in l]
    return p.returncode, notes, p.stderr


def makehuman_names():
    """makehuman-facs (served only when asked: --model) names through its own table (its
    config's arkit_names): jawOpen is its AU26, mouthUpperUpLeft its L10, browDownLeft half its
    bilateral AU4; its other descriptors keep their FACS names, on the server and in the CLI."""
    s = harness.Server(["--model", MH_FILE])
    try:
        mh_facs = [a["name"] for a in s.request("GET", "/v1/models/makehuman-facs").json()["aus"]]
        checks.check(len(mh_facs) == 47, "makehuman-facs has %d descriptors" % len(mh_facs))
        m = s.request("GET", "/v1/rig?names=arkit" + RES_Q)
        checks.check(m.status == 200, "makehuman-facs arkit rig: %d %s" % (m.status, m.body[:200]))
        m_names = targets(m.body)[0] if m.status == 200 else []
        checks.check(len(set(m_names)) == len(m_names) and all(n in ARKIT or n in mh_facs for n in m_names) and
                     {"jawOpen", "mouthUpperUpLeft", "mouthUpperUpRight", "browDownLeft", "AU23", "AU25"} <= set(m_names),
                     "makehuman-facs arkit rig: %s" % m_names)
        p = subprocess.run([PDEFACE, "rig", "--names", "arkit", "--model", MH_FILE, *CLI_RES, "--out",
                            os.path.join(OUT, "cli-makehuman-arkit.glb")], capture_output=True, text=True)
        checks.check(p.returncode == 0 and targets(open(os.path.join(OUT, "cli-makehuman-arkit.glb"), "rb").read())[0] == m_names,
                     "cli makehuman-facs arkit rig: exit %d %s" % (p.returncode, p.stderr[-300:]))
        m = s.request("GET", "/v1/face?aus=jawOpen:0.5,mouthUpperUp_L:0.5,browDownLeft:1,browDownRight:1" + RES_Q)
        checks.check(m.status == 200 and skipped_header(m) == [], "makehuman-facs ARKit names in a face: %d %r" %
                     (m.status, skipped_header(m)))
    finally:
        s.stop()


def main():
    os.makedirs(OUT, exist_ok=True)
    s = harness.Server()
    try:
        facts = s.request("GET", "/v1/models/ict-hifi").json()
        facs = [a["name"] for a in facts["aus"]]
        checks.check(len(facs) > 40, "ict-hifi has %d descriptors" % len(facs))

        # ---- FACS: every descriptor of the model, as /v1/rig, /v1/animate and the CLI name them.
        r = s.request("GET", "/v1/rig?aus=" + ",".join(facs) + RES_Q)
        names, info, _ = targets(r.body)
        checks.check(names == facs, "rig facs: %s" % names)
        checks.check(skipped_header(r) == [] and info["skipped"] == [], "rig facs: skipped %r" % info["skipped"])
        body = {"keyframes": [{"t": 0, "aus": {n: 0.0 for n in facs}}, {"t": 1, "aus": {n: 0.5 for n in facs}}],
                "resolution": RES}
        r = s.request("POST", "/v1/animate", body=body)
        a_names, a_info, g = targets(r.body)
        checks.check(sorted(a_names) == sorted(facs), "animate facs: %s" % a_names)
        checks.check(len(g["animations"][0]["channels"]) == 1, "animate facs: one weights channel")
        with open(os.path.join(OUT, "animate-facs.json"), "w") as f:
            json.dump({"keyframes": body["keyframes"]}, f)
        rc, notes, err = cli(["rig", "--names", "facs"] + sum((["--au", n] for n in facs), []), os.path.join(OUT, "cli-rig-facs.glb"))
        checks.check(rc == 0, "cli rig facs: exit %d %s" % (rc, err))
        if rc == 0:
            c_names, c_info, _ = targets(open(os.path.join(OUT, "cli-rig-facs.glb"), "rb").read())
            checks.check(c_names == facs, "cli rig facs: %s" % c_names)
            checks.check(list(c_info) == list(info) and c_info["resolution"] == info["resolution"] == RES,
                         "cli rig extras %r, server's %r" % (c_info, info))
        rc, notes, err = cli(["animate", "--names", "facs", "--request", os.path.join(OUT, "animate-facs.json")],
                             os.path.join(OUT, "cli-animate-facs.glb"))
        checks.check(rc == 0, "cli animate facs: exit %d %s" % (rc, err))
        if rc == 0:
            c_names, c_info, _ = targets(open(os.path.join(OUT, "cli-animate-facs.glb"), "rb").read())
            checks.check(c_names == a_names, "cli animate facs: %s, server %s" % (c_names, a_names))
            checks.check(list(c_info) == list(a_info) and c_info["resolution"] == RES, "cli animate extras %r" % c_info)
        # The two spellings of the rolls stay two targets under facs too.
        r = s.request("GET", "/v1/rig?aus=mouthRollLower,mouthRollUpper" + RES_Q)
        checks.check(targets(r.body)[0] == ["mouthRollLower", "mouthRollUpper"], "rig facs rolls: %s" % targets(r.body)[0])

        # ---- ARKit: all 52 (as trackers send them) on every route.
        r = s.request("GET", "/v1/rig?names=arkit&aus=" + ",".join(ARKIT) + RES_Q)
        checks.check(r.status == 200, "rig arkit all 52: %d %s" % (r.status, r.body[:200]))
        rig_names, rig_info, _ = targets(r.body)
        rig_skipped = skipped_header(r)
        checks.check(rig_info["skipped"] == rig_skipped, "rig arkit: extras.skipped %r, header %r" % (rig_info["skipped"], rig_skipped))
        checks.check(rig_names == [n for n in ARKIT if n in rig_names] and rig_skipped == [n for n in ARKIT if n in rig_skipped] and
                     sorted(rig_names + rig_skipped) == sorted(ARKIT),
                     "rig arkit: targets + skipped are the 52: %s + %s" % (rig_names, rig_skipped))
        for must in ["mouthRollLower", "mouthRollUpper", "mouthSmileLeft", "browInnerUp", "eyeBlinkLeft"]:
            checks.check(must in rig_names, "rig arkit: %s is a target" % must)
        for lacking in ["eyeLookDownLeft", "tongueOut", "mouthClose"]:
            checks.check(lacking in rig_skipped, "rig arkit: %s skipped" % lacking)
        # The default arkit rig: the same ARKit targets, then every descriptor no ARKit shape
        # uses under its FACS name (AU26, the bilateral AU12), so no descriptor is dropped.
        d = s.request("GET", "/v1/rig?names=arkit" + RES_Q)
        d_names, d_info, _ = targets(d.body)
        extra = d_names[len(rig_names):]
        checks.check(d_names[:len(rig_names)] == rig_names and skipped_header(d) == rig_skipped == d_info["skipped"],
                     "default arkit rig: %s skipped %s" % (d_names, skipped_header(d)))
        checks.check(extra == [n for n in facs if n in extra] and all(n not in ARKIT for n in extra) and
                     {"AU26", "AU12", "L1"} <= set(extra), "default arkit rig: FACS-named rest %s" % extra)
        weights = {n: 0.4 for n in ARKIT}
        weights.update({n: -0.3 for n in LIVE_LINK})  # radians, not weights: never range-checked
        for route in ["face", "synthesize"]:
            if route == "face":
                q = ",".join("%s:%s" % (n, w) for n, w in weights.items() if w >= 0 or n in LIVE_LINK)
                r = s.request("GET", "/v1/face?aus=" + urllib.parse.quote(q, safe=",:") + RES_Q)
            else:
                r = s.request("POST", "/v1/synthesize", body={"aus": weights, "resolution": RES})
            checks.check(r.status == 200, "%s arkit + Live Link: %d %s" % (route, r.status, r.body[:200]))
            checks.check(skipped_header(r) == rig_skipped + LIVE_LINK, "%s arkit: X-Skipped-Aus %r, rig's %r + Live Link" %
                         (route, skipped_header(r), rig_skipped))
        body = {"names": "arkit", "resolution": RES,
                "keyframes": [{"t": 0, "aus": {n: 0.0 for n in weights}}, {"t": 1, "aus": weights}]}
        r = s.request("POST", "/v1/animate", body=body)
        checks.check(r.status == 200, "animate arkit: %d %s" % (r.status, r.body[:200]))
        an, ai, _ = targets(r.body)
        # (A JSON object has no order: a keyframe's names come in name order.)
        checks.check(sorted(an) == sorted(rig_names), "animate arkit: targets %s, rig's %s" % (an, rig_names))
        checks.check(skipped_header(r) == ai["skipped"] and sorted(ai["skipped"]) == sorted(rig_skipped + LIVE_LINK),
                     "animate arkit: skipped %r" % ai["skipped"])
        with open(os.path.join(OUT, "animate-arkit.json"), "w") as f:
            json.dump({k: v for k, v in body.items() if k in ("keyframes",)}, f)
        rc, notes, err = cli(["rig", "--names", "arkit"] + sum((["--au", n] for n in ARKIT), []), os.path.join(OUT, "cli-rig-arkit.glb"))
        checks.check(rc == 0, "cli rig arkit: exit %d %s" % (rc, err))
        if rc == 0:
            c_names, c_info, _ = targets(open(os.path.join(OUT, "cli-rig-arkit.glb"), "rb").read())
            checks.check(c_names == rig_names and c_info["skipped"] == rig_skipped and notes == rig_skipped,
                         "cli rig arkit: %s skipped %s notes %s" % (c_names, c_info["skipped"], notes))
        rc, notes, err = cli(["animate", "--names", "arkit", "--request", os.path.join(OUT, "animate-arkit.json")],
                             os.path.join(OUT, "cli-animate-arkit.glb"))
        checks.check(rc == 0, "cli animate arkit: exit %d %s" % (rc, err))
        if rc == 0:
            c_names, c_info, _ = targets(open(os.path.join(OUT, "cli-animate-arkit.glb"), "rb").read())
            checks.check(c_names == an and c_info["skipped"] == ai["skipped"] and notes == ai["skipped"],
                         "cli animate arkit: %s skipped %s" % (c_names, c_info["skipped"]))

        # Expressions under arkit: every target an ARKit-52 name (the thesis preset's AUs).
        for names in ["arkit", "facs"]:
            r = s.request("POST", "/v1/animate", body={"preset": "thesis", "names": names, "resolution": RES})
            t, _, _ = targets(r.body)
            if names == "arkit":
                checks.check(all(n in ARKIT for n in t), "thesis preset arkit: non-ARKit targets %s" % [n for n in t if n not in ARKIT])
            else:
                checks.check(sorted(t) == sorted(["AU1", "AU2", "AU4", "AU6", "AU9", "AU12", "AU15", "AU17"]), "thesis facs: %s" % t)
        r = s.request("POST", "/v1/animate", body={"names": "arkit", "resolution": RES, "keyframes": [
            {"t": 0, "aus": {"mouthRollLower": 0}}, {"t": 1, "aus": {"mouthRollLower": 0.6, "mouthRollUpper": 0.2}}]})
        checks.check(targets(r.body)[0] == ["mouthRollLower", "mouthRollUpper"], "animate rolls: %s" % targets(r.body)[0])

        # ---- One policy for names the model lacks, on every route; AU99 the same error everywhere.
        lacking = ["AU23", "tongueOut", "HeadYaw"]
        for label, method, target, body in [
                ("face", "GET", "/v1/face?aus=AU12:0.5,AU23:0.5,tongueOut:0.5,HeadYaw:-0.2" + RES_Q, None),
                ("synthesize", "POST", "/v1/synthesize", {"aus": {"AU12": 0.5, "AU23": 0.5, "tongueOut": 0.5, "HeadYaw": -0.2}, "resolution": RES}),
                ("rig", "GET", "/v1/rig?aus=AU12,AU23,tongueOut,HeadYaw" + RES_Q, None),
                ("animate", "POST", "/v1/animate", {"resolution": RES, "keyframes": [{"t": 0, "aus": {"AU12": 0}},
                                                                                   {"t": 1, "aus": {"AU12": 0.5, "AU23": 0.5, "tongueOut": 0.5, "HeadYaw": -0.2}}]})]:
            r = s.request(method, target, body=body)
            checks.check(r.status == 200 and sorted(skipped_header(r)) == sorted(lacking), "%s lacking: %d X-Skipped-Aus %r" %
                         (label, r.status, skipped_header(r)))
            if label in ("rig", "animate") and r.status == 200:
                checks.check(targets(r.body)[1]["skipped"] == skipped_header(r), "%s lacking: extras.skipped" % label)
        for label, method, target, body in [
                ("face", "GET", "/v1/face?aus=AU99:0.5", None), ("synthesize", "POST", "/v1/synthesize", {"aus": {"AU99": 0.5}}),
                ("rig", "GET", "/v1/rig?aus=AU99", None), ("animate", "POST", "/v1/animate", {"keyframes": [{"t": 0, "aus": {"AU99": 1}}]})]:
            r = s.request(method, target, body=body)
            field = r.json()["error"]["field"] if r.status >= 400 else None
            checks.check(r.status == 404 and field.endswith("aus.AU99") and r.json()["error"]["code"] == "not_found",
                         "%s AU99: %d field %r" % (label, r.status, field))
        rc, notes, err = cli(["rig", "--au", "AU12", "--au", "AU23", "--au", "tongueOut", "--au", "HeadYaw"], os.path.join(OUT, "cli-lacking.glb"))
        checks.check(rc == 0 and notes == lacking, "cli rig lacking: exit %d notes %r" % (rc, notes))
        rc, notes, err = cli(["rig", "--au", "AU99"], os.path.join(OUT, "cli-au99.glb"))
        checks.check(rc != 0 and "AU99" in err, "cli rig AU99: exit %d %s" % (rc, err.strip()))

        # X-Skipped-Aus belongs to the request, not to the cached reply it shares bytes with.
        a = s.request("GET", "/v1/face?aus=AU12:0.3" + RES_Q)
        b = s.request("GET", "/v1/face?aus=AU12:0.3,AU23:1" + RES_Q)
        c = s.request("GET", "/v1/face?aus=AU12:0.3,12:0" + RES_Q)
        checks.check(a.header("ETag") == b.header("ETag") and b.header("X-Cache") == "hit", "same face, same ETag, a hit")
        checks.check(skipped_header(a) == [] and skipped_header(b) == ["AU23"] and skipped_header(c) == [],
                     "skipped per request: %r %r %r" % (skipped_header(a), skipped_header(b), skipped_header(c)))
    finally:
        s.stop()
    makehuman_names()
    checks.finish()


if __name__ == "__main__":
    main()
