#!/usr/bin/env python3
"""Builds and runs docker/Dockerfile (and the proxy's docker/nginx.Dockerfile) without a Docker
engine, to test the images where none runs.

Each stage's instructions are carried out as an engine would: FROM debian:bookworm[-slim] is a
Debian 12 minbase root made by debootstrap (cached), each stage an overlayfs over it; RUN is
`/bin/sh -c` chrooted in it with the stage's ENV, WORKDIR and USER; COPY takes the build
context filtered by the Dockerfile's .dockerignore, or another stage's files (--from). A
stage's files are cached under a hash of its base, instructions and copied files, as an
engine's layer cache is. Then the images are started as docker/compose.yaml starts them
(ENTRYPOINT + CMD as the image's USER, read-only root, the service's tmpfs mounts), the server
in a network namespace of its own and the proxy in the same one, and checked: the HEALTHCHECK
passes; the process is not root; /readyz and the bundled models are served; a Draco glb is
byte-identical to the host build's reply, directly and through the proxy; the page's whole
JavaScript module graph (three.js through its import map, the Draco decoder) is served; the
CLI runs; /admin/ is closed at the proxy; each STOPSIGNAL makes its process exit 0. Last, the
k8s Deployment's container is run from the image as the kubelet would (runAsUser, args,
read-only root, emptyDir mounts) and must pass its startup, readiness and liveness probes, run
its preStop and end on SIGTERM within the grace period; the manifests are cross-checked.

What differs from an engine: no image export, the base is debootstrap's minbase rather than
Docker Hub's image of the same release, and the containers share the host's kernel and user
ids without a user namespace or seccomp profile.

usage: docker/rehearse.py [--dockerfile F] [--proxy-dockerfile F] [--compose F] [--work DIR]
       [--host-server build/server/pdeface-server] [--keep]
Needs root, debootstrap, util-linux (unshare, nsenter), iproute2 and curl; network access to
the Debian archive (deb.debian.org) and the npm registry, as `docker build` would.
"""
import argparse
import hashlib
import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.parse

DEFAULT_PATH = "/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin"
HOST_CA_DIR = "/usr/local/share/ca-certificates"
# Node.js reads its extra certificate authorities from this variable; on a host that sets it,
# RUN gets it too (pointing at the stage's own bundle, which includes the host's CAs above).
BUILD_ENV = {"NODE_EXTRA_CA_CERTS": "/etc/ssl/certs/ca-certificates.crt"} if os.environ.get(
    "NODE_EXTRA_CA_CERTS") else {}
BASES = {"debian:bookworm": "bookworm", "debian:bookworm-slim": "bookworm"}
# What Docker Hub's -slim images leave out of every package installed into them.
SLIM_DPKG_EXCLUDES = """path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/man/*
path-exclude /usr/share/groff/*
path-exclude /usr/share/info/*
path-exclude /usr/share/locale/*
path-exclude /usr/share/lintian/*
path-exclude /usr/share/linda/*
"""
# The apt settings of Docker Hub's Debian images: no .deb files or package caches are kept.
DOCKER_CLEAN = """DPkg::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };
APT::Update::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };
Dir::Cache::pkgcache "";
Dir::Cache::srcpkgcache "";
"""
DEB822_SOURCES = """Types: deb
URIs: http://deb.debian.org/debian
Suites: bookworm bookworm-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg

Types: deb
URIs: http://deb.debian.org/debian-security
Suites: bookworm-security
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
"""


def log(msg):
    print(f"rehearse: {msg}", flush=True)


def fail(msg):
    print(f"rehearse: FAILED: {msg}", file=sys.stderr, flush=True)
    sys.exit(1)


def run(cmd, **kw):
    return subprocess.run(cmd, check=True, **kw)


# --- Dockerfile ---------------------------------------------------------------------------------

def parse_dockerfile(path):
    """Stages as dicts {name, base, instructions: [(op, args, line)]}."""
    stages, logical, start = [], "", 0
    lines = open(path, encoding="utf-8").read().split("\n")
    instructions = []
    for number, raw in enumerate(lines, 1):
        stripped = raw.strip()
        if not logical and (not stripped or stripped.startswith("#")):
            continue
        if logical and stripped.startswith("#"):
            continue  # comment lines inside a continued instruction are dropped, as Docker does
        if not logical:
            start = number
        if stripped.endswith("\\"):
            logical += stripped[:-1] + " "
            continue
        logical += stripped
        op, _, args = logical.partition(" ")
        instructions.append((op.upper(), args.strip(), start))
        logical = ""
    for op, args, line in instructions:
        if op == "FROM":
            m = re.fullmatch(r"(\S+)(?:\s+AS\s+(\S+))?", args, re.IGNORECASE)
            if not m:
                fail(f"{path}:{line}: cannot read FROM {args}")
            stages.append({"base": m.group(1), "name": m.group(2) or str(len(stages)), "instructions": []})
        elif not stages:
            fail(f"{path}:{line}: {op} before FROM")
        else:
            stages[-1]["instructions"].append((op, args, line))
    return stages


def exec_form(args, where):
    try:
        value = json.loads(args)
    except json.JSONDecodeError:
        value = None
    if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
        fail(f"{where}: only the exec (JSON array) form is rehearsed, got {args}")
    return value


def dockerignore_patterns(dockerfile, context):
    for candidate in (dockerfile + ".dockerignore", os.path.join(context, ".dockerignore")):
        if os.path.exists(candidate):
            lines = open(candidate, encoding="utf-8").read().splitlines()
            return [l.strip() for l in lines if l.strip() and not l.strip().startswith("#")]
    return []


def pattern_regex(pattern):
    """A .dockerignore pattern (Go's filepath.Match, plus ** for any number of directories)."""
    out, i = "", 0
    while i < len(pattern):
        c = pattern[i]
        if pattern.startswith("**/", i):
            out, i = out + "(?:.*/)?", i + 3
        elif pattern.startswith("**", i):
            out, i = out + ".*", i + 2
        elif c == "*":
            out, i = out + "[^/]*", i + 1
        elif c == "?":
            out, i = out + "[^/]", i + 1
        elif c == "[":
            end = pattern.find("]", i)
            out, i = out + pattern[i:end + 1].replace("[!", "[^"), end + 1
        else:
            out, i = out + re.escape(c), i + 1
    return re.compile(out + r"\Z")


def ignored(rel, patterns):
    """Docker's rule: the last pattern matching the path or one of its parents decides."""
    parts = rel.split("/")
    prefixes = ["/".join(parts[: i + 1]) for i in range(len(parts))]
    result = False
    for pattern in patterns:
        negate = pattern.startswith("!")
        regex = pattern_regex(os.path.normpath((pattern[1:] if negate else pattern).strip("/")))
        if any(regex.match(prefix) for prefix in prefixes):
            result = not negate
    return result


# --- roots, overlays, mounts --------------------------------------------------------------------

def mounts_under(path):
    path = os.path.realpath(path)
    points = []
    for line in open("/proc/self/mounts"):
        target = line.split()[1].replace("\\040", " ")
        if target == path or target.startswith(path + "/"):
            points.append(target)
    return points


def overlay_works(directory):
    """Whether an overlayfs can have its upper layer in directory (not on every file system:
    not on another overlayfs, for one)."""
    probe = tempfile.mkdtemp(prefix=".overlay-probe-", dir=directory)
    try:
        for d in ("lower", "upper", "work", "merged"):
            os.makedirs(os.path.join(probe, d))
        ok = subprocess.run(["mount", "-t", "overlay", "overlay", "-o",
                             f"lowerdir={probe}/lower,upperdir={probe}/upper,workdir={probe}/work",
                             f"{probe}/merged"], stderr=subprocess.DEVNULL).returncode == 0
        if ok:
            subprocess.run(["umount", f"{probe}/merged"])
        return ok
    finally:
        shutil.rmtree(probe, ignore_errors=True)


def remove_tree(path):
    """rm -rf that first unmounts what is mounted below (a bound /dev must never be emptied)."""
    if not os.path.lexists(path):
        return
    for target in sorted(mounts_under(path), key=len, reverse=True):
        subprocess.run(["umount", "-l", target], stderr=subprocess.DEVNULL)
    left = mounts_under(path)
    if left:
        fail(f"will not remove {path}: still mounted there: {', '.join(left)}")
    run(["rm", "-rf", "--one-file-system", path])


class Mounts:
    def __init__(self):
        self.points = []

    def mount(self, args, target):
        if not os.path.exists(target):
            os.makedirs(target)
        run(["mount", *args, target])
        self.points.append(target)

    def overlay(self, lowers, target, upper=None, work=None):
        """An overlayfs of the lower directories (first on top); read-only without an upper."""
        options = "lowerdir=" + ":".join(lowers) + (f",upperdir={upper},workdir={work}" if upper else "")
        self.mount(["-t", "overlay", "overlay", "-o", options], target)

    def unmount(self, target):
        run(["umount", target])
        self.points.remove(target)

    def unmount_all(self):
        for target in reversed(self.points):
            subprocess.run(["umount", "-l", target], stderr=subprocess.DEVNULL)
        self.points = []


def base_root(work, image):
    if image not in BASES:
        fail(f"FROM {image}: only {', '.join(BASES)} are rehearsed")
    suite = BASES[image]
    root = os.path.join(work, "bases", suite)
    if os.path.exists(os.path.join(root, ".rehearse-complete")):
        return root
    remove_tree(root)
    os.makedirs(os.path.dirname(root), exist_ok=True)
    log(f"debootstrap --variant=minbase {suite} (once; kept in {root})")
    t0 = time.time()
    run(["debootstrap", "--variant=minbase", suite, root, "http://deb.debian.org/debian"],
        stdout=subprocess.DEVNULL)
    if os.path.exists(os.path.join(root, "etc/apt/sources.list")):
        os.remove(os.path.join(root, "etc/apt/sources.list"))
    with open(os.path.join(root, "etc/apt/sources.list.d/debian.sources"), "w") as f:
        f.write(DEB822_SOURCES)
    run(["chroot", root, "apt-get", "clean"])
    with open(os.path.join(root, "etc/apt/apt.conf.d/docker-clean"), "w") as f:
        f.write(DOCKER_CLEAN)
    with open(os.path.join(root, "etc/hosts"), "w") as f:  # an engine bind-mounts its own
        f.write("127.0.0.1 localhost\n")
    open(os.path.join(root, ".rehearse-complete"), "w").close()
    log(f"base root made in {time.time() - t0:.0f} s")
    return root


def tree_digest(path, h):
    """Names, modes and contents of the files at path, into the hash h."""
    entries = [path] if not os.path.isdir(path) else sorted(
        os.path.join(d, f) for d, dirs, files in os.walk(path) for f in dirs + files)
    for e in entries:
        st = os.lstat(e)
        h.update(f"{os.path.relpath(e, path)}\0{st.st_mode}\0".encode())
        if os.path.islink(e):
            h.update(os.readlink(e).encode())
        elif os.path.isfile(e):
            with open(e, "rb") as f:
                h.update(hashlib.sha256(f.read()).digest())


def stage_key(spec, lower, context_dir, stages):
    """What a stage's files depend on: its base, its instructions, and what it copies."""
    h = hashlib.sha256()
    h.update(f"{spec['base']}\0{os.stat(os.path.join(lower, '.rehearse-complete')).st_mtime_ns}\0".encode())
    for op, args, _ in spec["instructions"]:
        h.update(f"{op} {args}\n".encode())
        if op == "COPY":
            words = shlex.split(args)
            source = next((w[len("--from="):] for w in words if w.startswith("--from=")), None)
            if source:
                h.update(stages[source].key.encode())
            else:
                for w in [w for w in words if not w.startswith("--")][:-1]:
                    tree_digest(os.path.join(context_dir, w.lstrip("/")) if w != "." else context_dir, h)
    return h.hexdigest()[:24]


class Stage:
    """One stage: an overlayfs on its base root. Its files (the overlay's upper directory) are
    kept in WORK/cache under a key of everything they depend on, as an engine's layer cache
    does, so that an unchanged stage is not built again."""

    def __init__(self, spec, work, mounts, image, context_dir, stages):
        self.name = spec["name"]
        self.base = spec["base"]
        self.instructions = spec["instructions"]
        self.dir = os.path.join(work, "stages", image, self.name)
        remove_tree(self.dir)
        for d in ("upper", "work", "root"):
            os.makedirs(os.path.join(self.dir, d))
        self.lower = base_root(work, self.base)
        self.key = stage_key(spec, self.lower, context_dir, stages)
        self.cache = os.path.join(work, "cache", self.key)
        self.cached = os.path.exists(self.cache + ".done")
        self.upper = self.cache if self.cached else os.path.join(self.dir, "upper")
        self.root = os.path.join(self.dir, "root")
        mounts.overlay([self.lower], self.root, self.upper, f"{self.dir}/work")
        if self.base.endswith("-slim"):
            with open(os.path.join(self.root, "etc/dpkg/dpkg.cfg.d/docker-slim"), "w") as f:
                f.write(SLIM_DPKG_EXCLUDES)
        shutil.copy("/etc/resolv.conf", os.path.join(self.root, "etc/resolv.conf"))
        self.env = {"PATH": DEFAULT_PATH}
        self.workdir = "/"
        self.user = None  # root
        self.config = {"Entrypoint": [], "Cmd": [], "Healthcheck": None, "StopSignal": "SIGTERM", "Expose": []}

    def path(self, inside):
        return os.path.join(self.root, inside.lstrip("/"))


def user_ids(root, user):
    """'10001:10001', 'name' or 'name:group' resolved in the root's own /etc/passwd."""
    name, _, group = user.partition(":")
    passwd = {l.split(":")[0]: l.split(":") for l in open(os.path.join(root, "etc/passwd")).read().splitlines() if l}
    groups = {l.split(":")[0]: l.split(":") for l in open(os.path.join(root, "etc/group")).read().splitlines() if l}
    if name.isdigit():
        uid = int(name)
        gid = next((int(e[3]) for e in passwd.values() if int(e[2]) == uid), uid)
    elif name in passwd:
        uid, gid = int(passwd[name][2]), int(passwd[name][3])
    else:
        fail(f"USER {user}: no such user in the image")
    if group:
        gid = int(group) if group.isdigit() else int(groups[group][2])
    home = next((e[5] for e in passwd.values() if int(e[2]) == uid), "/")
    return uid, gid, home


def chroot_command(stage, argv, user=None, root=None, build_env=None):
    """argv run in the stage's root (or another view of it) as Docker would run it."""
    user = user if user is not None else stage.user
    environment = dict(build_env or {})
    environment.update(stage.env)
    prefix = ["chroot"]
    if user:
        uid, gid, home = user_ids(root or stage.root, user)
        prefix.append(f"--userspec={uid}:{gid}")
        environment.setdefault("HOME", home)
    else:
        environment.setdefault("HOME", "/root")
    environment.setdefault("HOSTNAME", "rehearsal")
    return [*prefix, root or stage.root, "/usr/bin/env", "-i", "-C", stage.workdir,
            *[f"{k}={v}" for k, v in environment.items()], *argv]


def copy_into(src, dst_root, dest, many):
    target = os.path.join(dst_root, dest.lstrip("/"))
    if os.path.isdir(src):
        os.makedirs(target, exist_ok=True)
        shutil.copytree(src, target, symlinks=True, dirs_exist_ok=True)
        return
    if dest.endswith("/") or many or os.path.isdir(target):
        target = os.path.join(target, os.path.basename(src))
    os.makedirs(os.path.dirname(target), exist_ok=True)
    shutil.copy2(src, target, follow_symlinks=False)


def may_reinclude(rel_dir, patterns):
    """Whether a '!' pattern could match a path below rel_dir (so it must be walked into)."""
    depth = len(rel_dir.split("/"))
    for pattern in patterns:
        if not pattern.startswith("!"):
            continue
        parts = os.path.normpath(pattern[1:].strip("/")).split("/")
        if "**" in parts[:depth] or (len(parts) > depth and all(
                pattern_regex(p).match(r) for p, r in zip(parts[:depth], rel_dir.split("/")))):
            return True
    return False


def filtered_context(context, patterns, into):
    """The build context as the engine sends it: .dockerignore'd paths left out."""
    for dirpath, dirnames, filenames in os.walk(context):
        rel_dir = os.path.relpath(dirpath, context)
        rel_dir = "" if rel_dir == "." else rel_dir
        dirnames[:] = [d for d in dirnames
                       if not ignored(f"{rel_dir}/{d}" if rel_dir else d, patterns)
                       or may_reinclude(f"{rel_dir}/{d}" if rel_dir else d, patterns)]
        for f in filenames:
            rel = f"{rel_dir}/{f}" if rel_dir else f
            if not ignored(rel, patterns):
                os.makedirs(os.path.join(into, rel_dir), exist_ok=True)
                shutil.copy2(os.path.join(dirpath, f), os.path.join(into, rel), follow_symlinks=False)


def build(dockerfile, context_dir, work, mounts, image):
    """The image's final stage, built (its root stays mounted until mounts are unmounted)."""
    stages_spec = parse_dockerfile(dockerfile)
    stages = {}
    t_build = time.time()
    for spec in stages_spec:
        t0 = time.time()
        stage = Stage(spec, work, mounts, image, context_dir, stages)
        stages[stage.name] = stage
        log(f"{image}: stage {stage.name}: FROM {stage.base}" + (f" (cached: {stage.key})" if stage.cached else ""))
        for op, args, line in stage.instructions:
            where = f"line {line}"
            if op == "ENV":
                pairs = re.findall(r'(\w+)=("[^"]*"|\S+)', args)
                if not pairs:
                    fail(f"{where}: only the ENV KEY=value form is rehearsed")
                for k, v in pairs:
                    stage.env[k] = v.strip('"')
            elif op == "WORKDIR":
                stage.workdir = os.path.normpath(os.path.join(stage.workdir, args))
                os.makedirs(stage.path(stage.workdir), exist_ok=True)
            elif op == "USER":
                stage.user = args
            elif op in ("RUN", "COPY") and stage.cached:
                pass
            elif op == "RUN":
                log(f"  RUN ({where}) {args[:100]}{'...' if len(args) > 100 else ''}")
                t = time.time()
                stage_mounts = Mounts()
                try:
                    stage_mounts.mount(["-t", "proc", "proc"], stage.path("/proc"))
                    stage_mounts.mount(["--rbind", "/dev"], stage.path("/dev"))
                    stage_mounts.mount(["-t", "sysfs", "-o", "ro", "sysfs"], stage.path("/sys"))
                    if os.path.isdir(HOST_CA_DIR) and os.listdir(HOST_CA_DIR):
                        # The build host's own certificate authorities (a TLS-inspecting proxy
                        # to the npm registry, say), as a build daemon configured for that host
                        # would trust them: present during RUN, never copied into a layer.
                        stage_mounts.mount(["--bind", "-o", "ro", HOST_CA_DIR], stage.path(HOST_CA_DIR))
                    log_path = os.path.join(work, "logs", f"{image}-{stage.name}-line{line}.log")
                    os.makedirs(os.path.dirname(log_path), exist_ok=True)
                    with open(log_path, "w") as out:
                        rc = subprocess.run(chroot_command(stage, ["/bin/sh", "-c", args], build_env=BUILD_ENV),
                                            stdout=out,
                                            stderr=subprocess.STDOUT).returncode
                finally:
                    stage_mounts.unmount_all()
                if rc != 0:
                    sys.stderr.write("".join(open(log_path, errors="replace").readlines()[-60:]))
                    fail(f"stage {stage.name}, {where}: RUN exited {rc} (whole output in {log_path})")
                log(f"  RUN done in {time.time() - t:.0f} s (output in {log_path})")
            elif op == "COPY":
                words = shlex.split(args)
                source_root = context_dir
                while words and words[0].startswith("--"):
                    flag = words.pop(0)
                    if flag.startswith("--from="):
                        source_root = stages[flag[len("--from="):]].root
                    else:
                        fail(f"{where}: COPY {flag} is not rehearsed")
                *sources, dest = words
                dest = dest if dest.startswith("/") else os.path.join(stage.workdir, dest) + (
                    "/" if dest.endswith("/") or dest == "." else "")
                for s in sources:
                    src = os.path.join(source_root, s.lstrip("/")) if s != "." else source_root
                    if not os.path.exists(src):
                        fail(f"{where}: COPY source {s} does not exist")
                    copy_into(src, stage.root, dest, len(sources) > 1)
            elif op == "EXPOSE":
                stage.config["Expose"] += args.split()
            elif op == "ENTRYPOINT":
                stage.config["Entrypoint"] = exec_form(args, where)
            elif op == "CMD":
                stage.config["Cmd"] = exec_form(args, where)
            elif op == "STOPSIGNAL":
                stage.config["StopSignal"] = args
            elif op == "HEALTHCHECK":
                opts = dict(re.findall(r"--([a-z-]+)=(\S+)", args))
                cmd = re.search(r"\bCMD\s+(.*)$", args)
                if not cmd:
                    fail(f"{where}: HEALTHCHECK without CMD")
                seconds = lambda v, d: float(v.rstrip("s")) if v else d
                stage.config["Healthcheck"] = {
                    "test": exec_form(cmd.group(1), where),
                    "interval": seconds(opts.get("interval"), 30), "timeout": seconds(opts.get("timeout"), 30),
                    "start_period": seconds(opts.get("start-period"), 0), "retries": int(opts.get("retries", 3))}
            else:
                fail(f"{where}: {op} is not rehearsed")
        if not stage.cached:
            # Into the cache at once, so that a later failure does not lose it.
            mounts.unmount(stage.root)
            remove_tree(stage.cache)
            os.makedirs(os.path.dirname(stage.cache), exist_ok=True)
            os.rename(stage.upper, stage.cache)
            open(stage.cache + ".done", "w").close()
            stage.upper = stage.cache
            mounts.overlay([stage.lower], stage.root, stage.upper, f"{stage.dir}/work")
        log(f"{image}: stage {stage.name} built in {time.time() - t0:.0f} s")
    final = stages[stages_spec[-1]["name"]]
    final.all_stages = list(stages.values())
    log(f"{image}: image = base {du_bytes(final.lower) / 2**20:.0f} MiB (debootstrap minbase) + "
        f"{du_bytes(final.upper) / 2**20:.1f} MiB of the {final.name} stage's files; "
        f"built in {time.time() - t_build:.0f} s")
    return final


# --- running the image --------------------------------------------------------------------------

def du_bytes(path):
    out = subprocess.run(["du", "-sb", path], capture_output=True, text=True, check=True).stdout
    return int(out.split()[0])


def compose_service(compose, service):
    """read_only and tmpfs of one service of docker/compose.yaml (its flow-list form only)."""
    text = open(compose, encoding="utf-8").read()
    m = re.search(rf"^  {service}:\n(.*?)(?=^  \S|\Z)", text, re.M | re.S)
    if not m:
        fail(f"{compose} has no service {service}")
    block = m.group(1)
    tmpfs = re.search(r"^\s+tmpfs:\s*\[([^\]]*)\]", block, re.M)
    return {"read_only": bool(re.search(r"^\s+read_only:\s*true", block, re.M)),
            "tmpfs": [t.strip() for t in tmpfs.group(1).split(",")] if tmpfs else []}


class Container:
    """An image's root as compose runs it (read-only, tmpfs mounts) in a network namespace of
    its own, or in another container's (as a compose network joins them, one address here)."""

    def __init__(self, stage, work, mounts, name, service, network_of=None, hosts=None, user=None, argv=None):
        self.stage = stage
        self.name = name
        self.user = user or stage.user  # a pod's runAsUser overrides the image's USER
        self.argv = argv  # a pod's command/args override ENTRYPOINT/CMD
        self.root = os.path.join(work, "containers", name)
        remove_tree(self.root)
        if service["read_only"]:
            mounts.overlay([stage.upper, stage.lower], self.root)
        else:
            rw = os.path.join(work, "containers", name + ".rw")
            os.makedirs(os.path.join(rw, "upper"))
            os.makedirs(os.path.join(rw, "work"))
            mounts.overlay([stage.upper, stage.lower], self.root, f"{rw}/upper", f"{rw}/work")
        mounts.mount(["-t", "proc", "proc"], os.path.join(self.root, "proc"))
        mounts.mount(["--rbind", "/dev"], os.path.join(self.root, "dev"))
        for t in service["tmpfs"]:
            mounts.mount(["-t", "tmpfs", "-o", "size=64m", "tmpfs"], os.path.join(self.root, t.lstrip("/")))
        if hosts:
            hosts_file = os.path.join(work, "containers", name + ".hosts")
            with open(hosts_file, "w") as f:
                f.write("127.0.0.1 localhost\n" + "".join(f"127.0.0.1 {h}\n" for h in hosts))
            mounts.mount(["--bind", "-o", "ro", hosts_file], os.path.join(self.root, "etc/hosts"))
        self.netns = None
        if network_of:
            self.ns = network_of.ns
        else:
            self.netns = subprocess.Popen(["unshare", "--net", "sleep", "infinity"])
            time.sleep(0.2)
            self.ns = ["nsenter", f"--net=/proc/{self.netns.pid}/ns/net"]
            run([*self.ns, "ip", "link", "set", "lo", "up"])
        self.process = None

    def command(self, argv, user):
        return [*self.ns, *chroot_command(self.stage, argv, user=user, root=self.root)]

    def start(self, log_path):
        c = self.stage.config
        argv = self.argv or c["Entrypoint"] + c["Cmd"]
        log(f"{self.name}: run: {' '.join(argv)} (user {self.user or 'root'})")
        self.log = open(log_path, "w")
        self.process = subprocess.Popen(self.command(argv, self.user), stdout=self.log, stderr=subprocess.STDOUT)

    def inside(self, argv, timeout):
        return subprocess.run(self.command(argv, self.user), capture_output=True, timeout=timeout).returncode

    def host(self, argv, **kw):
        return subprocess.run([*self.ns, *argv], capture_output=True, **kw)

    def stop(self, timeout=15, signal_name=None):
        name = signal_name or self.stage.config["StopSignal"]
        self.process.send_signal(getattr(signal, name if name.startswith("SIG") else "SIG" + name))
        try:
            return self.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            return None

    def close(self):
        if self.process and self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        if self.netns:
            self.netns.kill()
            self.netns.wait()


def keep_cache(work, stages):
    """Cache entries that no stage of this run used are dropped."""
    cache = os.path.join(work, "cache")
    used = {s.key for s in stages}
    for entry in os.listdir(cache):
        if entry.split(".")[0] not in used:
            p = os.path.join(cache, entry)
            remove_tree(p) if os.path.isdir(p) else os.remove(p)


class Checks:
    def __init__(self):
        self.results = []

    def __call__(self, ok, what):
        self.results.append((bool(ok), what))
        log(f"  {'ok    ' if ok else 'FAILED'} {what}")
        return ok


def http_get(container, url, out=None):
    """The status code of GET url, from inside the container's network ('000' if none)."""
    r = container.host(["curl", "-sS", "--max-time", "30", "-o", out or "/dev/null", "-w", "%{http_code}", url],
                       text=True)
    return r.stdout.strip()


def process_uid(container):
    """The real uid of the container's process, from /proc ('?' once it has exited)."""
    if container.process.poll() is not None:
        return "?"
    status = open(f"/proc/{container.process.pid}/status").read()
    return next((l.split()[1] for l in status.splitlines() if l.startswith("Uid:")), "?")


def wait_healthy(container, check):
    hc = container.stage.config["Healthcheck"]
    if not check(hc, f"{container.name}: the image has a HEALTHCHECK"):
        return False
    t0 = time.time()
    deadline = t0 + hc["start_period"] + hc["retries"] * hc["interval"]
    while time.time() < deadline and container.process.poll() is None:
        try:
            if container.inside(hc["test"], hc["timeout"]) == 0:
                return check(True, f"{container.name}: HEALTHCHECK passes ({time.time() - t0:.1f} s after start)")
        except subprocess.TimeoutExpired:
            pass
        time.sleep(0.5)
    return check(False, f"{container.name}: HEALTHCHECK passes (exit status {container.process.poll()})")


def module_graph(container, base, index, work):
    """The page's JavaScript module graph, followed as a browser would: from its module scripts
    through static and dynamic imports (bare names resolved by its import map), plus the files
    DRACOLoader fetches from its decoder path. Returns (served, missing) URL paths."""
    if not os.path.exists(index):
        return [], ["/"]
    html = open(index, encoding="utf-8").read()
    m = re.search(r'<script type="importmap">(.*?)</script>', html, re.S)
    import_map = json.loads(m.group(1))["imports"] if m else {}
    queue = [urllib.parse.urljoin("/", src) for src in re.findall(r'<script type="module" src="([^"]+)"', html)]
    seen, served, missing = set(queue), [], []
    scratch = os.path.join(work, "module.js")
    while queue:
        path = queue.pop()
        if http_get(container, base + path, scratch) != "200":
            missing.append(path)
            continue
        served.append(path)
        if not path.endswith(".js"):
            continue
        text = open(scratch, encoding="utf-8", errors="replace").read()
        specs = re.findall(r"""(?:^|[;\s}])(?:import|export)\s[^'";]*?\sfrom\s*['"]([^'"]+)['"]""", text, re.M)
        specs += re.findall(r"""(?:^|[;\s])import\s*\(?\s*['"]([^'"]+)['"]""", text, re.M)
        targets = []
        if "/node_modules/" not in path:  # the page's own code (three's comments show examples)
            for decoder_path in re.findall(r"""setDecoderPath\(\s*['"]([^'"]+)['"]""", text):
                # fetched relative to the document, not to the module
                targets += [urllib.parse.urljoin("/", decoder_path + f)
                            for f in ("draco_wasm_wrapper.js", "draco_decoder.wasm", "draco_decoder.js")]
        for spec in specs:
            if spec.startswith(("./", "../", "/")):
                target = urllib.parse.urljoin(path, spec)
            elif spec in import_map:
                target = urllib.parse.urljoin("/", import_map[spec])
            else:
                prefix = max((k for k in import_map if k.endswith("/") and spec.startswith(k)), key=len, default=None)
                if prefix is None:
                    missing.append(f"{spec} (imported by {path}, not in the import map)")
                    continue
                target = urllib.parse.urljoin("/", import_map[prefix] + spec[len(prefix):])
            targets.append(target)
        for target in targets:
            if target not in seen:
                seen.add(target)
                queue.append(target)
    return served, missing


FACE = "/v1/face?aus=AU1:0.6,AU12:0.8&format=glb&compression=draco"


def check_pdeface(container, work, host_server, check):
    stage = container.stage
    wait_healthy(container, check)
    uid = user_ids(container.root, container.user)[0] if container.user else 0
    running = process_uid(container)
    check(uid != 0 and running == str(uid), f"runs as the image's user ({running}, not root)")
    port = next((p.split("/")[0] for p in stage.config["Expose"]), "8080")
    base = f"http://127.0.0.1:{port}"
    check(http_get(container, base + "/readyz") == "200", "GET /readyz is 200")
    models_path = os.path.join(work, "models.json")
    check(http_get(container, base + "/v1/models", models_path) == "200", "GET /v1/models is 200")
    models = json.load(open(models_path)) if os.path.exists(models_path) else {}
    ids = [m["id"] for m in models.get("models", [])]
    check({"ict-hifi", "ict-thesis"} <= set(ids), f"the bundled models are served ({', '.join(ids)})")
    image_glb = os.path.join(work, "image-face.glb")
    check(http_get(container, base + FACE, image_glb) == "200", f"GET {FACE} is 200")
    index = os.path.join(work, "index.html")
    check(http_get(container, base + "/", index) == "200" and b"three" in open(index, "rb").read(),
          "GET / serves the web page")
    served, missing = module_graph(container, base, index, work)
    check(len(served) > 10 and not missing, f"every module the page imports, through its import map, and the Draco "
          f"decoder files are served ({len(served)} files" + (f"; missing {', '.join(missing)})" if missing else ")"))
    if host_server:
        # The same request to the host's build: the image must serve the same bytes.
        with tempfile.TemporaryDirectory() as tmp:
            srv = subprocess.Popen([*container.ns, host_server, "--port", "18080", "--web-root", ""],
                                   stdout=subprocess.DEVNULL, stderr=open(os.path.join(tmp, "log"), "w"))
            try:
                ref = os.path.join(tmp, "host.glb")
                for _ in range(300):
                    if container.host(["curl", "-sf", "-o", ref, "http://127.0.0.1:18080" + FACE]).returncode == 0:
                        break
                    time.sleep(0.1)
                same = os.path.exists(ref) and os.path.exists(image_glb) and open(ref, "rb").read() == open(
                    image_glb, "rb").read()
                size = os.path.getsize(image_glb) if os.path.exists(image_glb) else 0
                check(same, f"the glb is byte-identical to the host build's reply ({size:,} B)")
            finally:
                srv.terminate()
                srv.wait()
    cli = container.inside(["/usr/local/bin/pdeface", "--help"], 30)
    check(cli == 0, f"the pdeface CLI in the image runs (pdeface --help: exit {cli})")
    return image_glb


def check_proxy(proxy, image_glb, check):
    port = next((p.split("/")[0] for p in proxy.stage.config["Expose"]), "80")
    base = f"http://127.0.0.1:{port}"
    code = "000"
    for _ in range(100):  # nginx has no HEALTHCHECK: wait for it to answer
        code = http_get(proxy, base + "/healthz")
        if code == "200" or proxy.process.poll() is not None:
            break
        time.sleep(0.1)
    check(code == "200", f"nginx: GET /healthz through the proxy is 200 (got {code})")
    via = image_glb + ".via-nginx"
    check(http_get(proxy, base + FACE, via) == "200" and os.path.exists(image_glb)
          and open(via, "rb").read() == open(image_glb, "rb").read(),
          "nginx: the glb through the proxy is byte-identical to the server's")
    check(http_get(proxy, base + "/admin/reload") == "404", "nginx: /admin/ is not exposed (404)")


def k8s_documents(directory):
    import yaml  # python3-yaml (scripts/packages.d/docker.txt)
    docs = []
    for name in sorted(os.listdir(directory)):
        if name.endswith(".yaml"):
            docs += [(name, d) for d in yaml.safe_load_all(open(os.path.join(directory, name))) if d]
    return docs


def k8s_problems(directory):
    """What would make `kubectl apply -k` of the directory fail or not serve: kustomization
    resources, Service to Deployment selectors and ports, the HPA's target and CPU request."""
    docs = k8s_documents(directory)
    by_kind = {}
    for name, d in docs:
        by_kind.setdefault(d.get("kind"), []).append((name, d))
    problems = []
    kustomization = [d for _, d in by_kind.get("Kustomization", [])]
    files = sorted(n for n in os.listdir(directory) if n.endswith(".yaml") and n != "kustomization.yaml")
    if not kustomization or sorted(kustomization[0].get("resources", [])) != files:
        problems.append(f"kustomization.yaml does not list exactly {', '.join(files)}")
    deployments = {d["metadata"]["name"]: d for _, d in by_kind.get("Deployment", [])}
    for _, svc in by_kind.get("Service", []):
        selector = svc["spec"].get("selector", {})
        targets = [d for d in deployments.values()
                   if selector and all(d["spec"]["template"]["metadata"]["labels"].get(k) == v for k, v in selector.items())]
        if not targets:
            problems.append(f"Service {svc['metadata']['name']} selects no Deployment's pods")
        for port in svc["spec"].get("ports", []):
            named = {p.get("name") for d in targets for c in d["spec"]["template"]["spec"]["containers"]
                     for p in c.get("ports", [])}
            numbered = {p.get("containerPort") for d in targets for c in d["spec"]["template"]["spec"]["containers"]
                        for p in c.get("ports", [])}
            if port.get("targetPort") not in named | numbered:
                problems.append(f"Service {svc['metadata']['name']} targets port {port.get('targetPort')}, "
                                "which no selected container declares")
    for _, hpa in by_kind.get("HorizontalPodAutoscaler", []):
        ref = hpa["spec"]["scaleTargetRef"]
        target = deployments.get(ref["name"]) if ref.get("kind") == "Deployment" else None
        if not target:
            problems.append(f"HorizontalPodAutoscaler {hpa['metadata']['name']} scales no Deployment here")
            continue
        uses_cpu = any(m.get("resource", {}).get("name") == "cpu" for m in hpa["spec"].get("metrics", []))
        if uses_cpu and not all(c.get("resources", {}).get("requests", {}).get("cpu")
                                for c in target["spec"]["template"]["spec"]["containers"]):
            problems.append(f"HorizontalPodAutoscaler {hpa['metadata']['name']} scales on CPU, but a container "
                            "requests no CPU")
    return problems


def pod_container(directory):
    """The Deployment's pod as the kubelet would run its first container: user, argv,
    read-only root, emptyDir mounts, probes, preStop, grace period."""
    docs = k8s_documents(directory)
    deployment = next(d for _, d in docs if d.get("kind") == "Deployment")
    pod = deployment["spec"]["template"]["spec"]
    c = pod["containers"][0]
    security = {**pod.get("securityContext", {}), **c.get("securityContext", {})}
    empty_dirs = {v["name"] for v in pod.get("volumes", []) if "emptyDir" in v}
    ports = {p.get("name"): p["containerPort"] for p in c.get("ports", [])}
    user = None
    if "runAsUser" in security:
        user = f"{security['runAsUser']}:{security.get('runAsGroup', security['runAsUser'])}"
    return {"image": c["image"], "command": c.get("command"), "args": c.get("args"), "user": user,
            "run_as_non_root": security.get("runAsNonRoot", False),
            "service": {"read_only": security.get("readOnlyRootFilesystem", False),
                        "tmpfs": [m["mountPath"] for m in c.get("volumeMounts", []) if m["name"] in empty_dirs]},
            "probes": {k: c[k] for k in ("startupProbe", "readinessProbe", "livenessProbe") if k in c},
            "ports": ports, "pre_stop": c.get("lifecycle", {}).get("preStop", {}).get("exec", {}).get("command"),
            "grace": pod.get("terminationGracePeriodSeconds", 30)}


def check_pod(image, work, mounts, k8s_dir, compose, check):
    """The Deployment's container run from the image as the kubelet runs it, in a fresh network
    namespace: its probes must pass in their thresholds, its preStop must run, and SIGTERM
    must end it within the grace period."""
    spec = pod_container(k8s_dir)
    compose_image = re.search(r"^  pdeface:\n(?:.*\n)*?    image:\s*(\S+)", open(compose).read(), re.M)
    check(compose_image and compose_image.group(1) == spec["image"],
          f"k8s: the Deployment runs the image compose builds ({spec['image']})")
    if spec["command"]:
        argv = spec["command"] + (spec["args"] or [])
    else:
        argv = image.config["Entrypoint"] + (spec["args"] if spec["args"] is not None else image.config["Cmd"])
    pod = Container(image, work, mounts, "pod", spec["service"], user=spec["user"], argv=argv)
    try:
        pod.start(os.path.join(work, "pod.log"))

        def probe(name, attempts):
            """Passes within `attempts` tries, one every periodSeconds (initialDelaySeconds only
            postpones the first; it is not waited out here)."""
            p = spec["probes"][name]
            get = p["httpGet"]
            port = spec["ports"].get(get["port"], get["port"])
            t0 = time.time()
            for attempt in range(attempts):
                if attempt:
                    time.sleep(p.get("periodSeconds", 10))
                code = pod.host(["curl", "-s", "-o", "/dev/null", "-w", "%{http_code}", "--max-time",
                                 str(p.get("timeoutSeconds", 1)), f"http://127.0.0.1:{port}{get['path']}"],
                                text=True).stdout.strip()
                if 200 <= int(code or 0) < 400:
                    return check(True, f"k8s: {name} GET {get['path']} on port {get['port']} passes "
                                       f"(try {attempt + 1}, {time.time() - t0:.1f} s)")
            return check(False, f"k8s: {name} GET {get['path']} passes within {attempts} tries (last: {code})")

        # The kubelet runs the startup probe first, and the others once it has passed. Startup
        # must pass within its failureThreshold; readiness is polled until it passes (bounded
        # here at a minute); liveness must pass before failureThreshold failures restart it.
        if "startupProbe" in spec["probes"]:
            probe("startupProbe", spec["probes"]["startupProbe"].get("failureThreshold", 3))
        if "readinessProbe" in spec["probes"]:
            probe("readinessProbe", max(1, int(60 / spec["probes"]["readinessProbe"].get("periodSeconds", 10))))
        if "livenessProbe" in spec["probes"]:
            probe("livenessProbe", spec["probes"]["livenessProbe"].get("failureThreshold", 3))
        # Once it serves (before then the process may still be chroot, not yet setuid).
        uid = user_ids(pod.root, pod.user)[0] if pod.user else 0
        running = process_uid(pod)
        check(running == str(uid) and (not spec["run_as_non_root"] or uid != 0),
              f"k8s: runs as runAsUser {uid} (process uid {running}), and runAsNonRoot holds")
        if spec["pre_stop"]:
            t0 = time.time()
            rc = pod.inside(spec["pre_stop"], spec["grace"])
            check(rc == 0, f"k8s: preStop {' '.join(spec['pre_stop'])} runs in the image (exit {rc}, "
                           f"{time.time() - t0:.1f} s)")
        left = spec["grace"] - (time.time() - t0 if spec["pre_stop"] else 0)
        code = pod.stop(timeout=max(left, 1), signal_name="SIGTERM")
        check(code == 0, f"k8s: SIGTERM ends it with exit code 0 within terminationGracePeriodSeconds "
                         f"({spec['grace']} s; got {code})")
    finally:
        pod.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dockerfile", default="docker/Dockerfile")
    ap.add_argument("--proxy-dockerfile", default="docker/nginx.Dockerfile",
                    help="the proxy image, run in front of the server as compose.yaml does ('' to skip)")
    ap.add_argument("--compose", default="docker/compose.yaml")
    ap.add_argument("--k8s", default="docker/k8s", help="the manifests whose Deployment's pod is run too ('' to skip)")
    ap.add_argument("--context", default=".")
    ap.add_argument("--work", default="build-image")
    ap.add_argument("--host-server", default="build/server/pdeface-server",
                    help="a pdeface-server built on the host, whose reply the image's must equal ('' to skip)")
    ap.add_argument("--keep", action="store_true", help="leave the stages' roots (in WORK/stages)")
    a = ap.parse_args()
    if os.geteuid() != 0:
        print("rehearse: needs root (mount, chroot)", file=sys.stderr)
        sys.exit(77)
    try:
        import yaml  # noqa: F401
    except ImportError:
        print("rehearse: python3-yaml is missing (scripts/setup.sh installs it)", file=sys.stderr)
        sys.exit(77)
    for tool in ("debootstrap", "unshare", "nsenter", "ip", "curl", "mount"):
        if not shutil.which(tool):
            print(f"rehearse: {tool} is missing (scripts/setup.sh installs it)", file=sys.stderr)
            sys.exit(77)
    work = os.path.abspath(a.work)
    os.makedirs(work, exist_ok=True)
    if not overlay_works(work):
        # The checkout's file system cannot hold overlay layers: use one that can.
        fallback = next((d for d in ("/var/tmp", "/tmp") if overlay_works(d)), None)
        if not fallback:
            fail(f"overlayfs cannot be mounted with its layers in {work}, /var/tmp or /tmp")
        log(f"overlayfs layers cannot live in {work}; using {fallback}/pdeface-image instead")
        work = os.path.join(fallback, "pdeface-image")
        os.makedirs(work, exist_ok=True)
    host_server = os.path.abspath(a.host_server) if a.host_server and os.path.exists(a.host_server) else ""
    mounts = Mounts()
    context_dir = os.path.join(work, "context")
    remove_tree(context_dir)
    os.makedirs(context_dir)
    filtered_context(os.path.abspath(a.context), dockerignore_patterns(a.dockerfile, a.context), context_dir)
    log(f"build context: {du_bytes(context_dir):,} B after {a.dockerfile}.dockerignore")
    check = Checks()
    containers = []
    try:
        server_image = build(a.dockerfile, context_dir, work, mounts, "pdeface")
        proxy_image = None
        if a.proxy_dockerfile:
            proxy_context = os.path.join(work, "context-proxy")
            remove_tree(proxy_context)
            os.makedirs(proxy_context)
            filtered_context(os.path.abspath(a.context), dockerignore_patterns(a.proxy_dockerfile, a.context),
                             proxy_context)
            proxy_image = build(a.proxy_dockerfile, proxy_context, work, mounts, "nginx")
        mounts.unmount_all()  # the containers get read-only views of the images' layers
        keep_cache(work, [s for image in (server_image, proxy_image) if image for s in image.all_stages])
        server = Container(server_image, work, mounts, "pdeface", compose_service(a.compose, "pdeface"))
        containers.append(server)
        server.start(os.path.join(work, "pdeface.log"))
        image_glb = check_pdeface(server, work, host_server, check)
        if proxy_image:
            # One replica behind the proxy, named as compose names it.
            proxy = Container(proxy_image, work, mounts, "nginx", compose_service(a.compose, "nginx"),
                              network_of=server, hosts=["pdeface"])
            containers.append(proxy)
            proxy.start(os.path.join(work, "nginx.log"))
            check_proxy(proxy, image_glb, check)
            code = proxy.stop()
            check(code == 0, f"nginx: {proxy_image.config['StopSignal']} stops it with exit code 0 (got {code})")
        code = server.stop()
        check(code == 0, f"{server_image.config['StopSignal']} stops the server with exit code 0 (got {code})")
        if a.k8s:
            problems = k8s_problems(a.k8s)
            check(not problems, "k8s: the manifests agree (kustomization, Service selector and port, HPA target "
                                "and CPU request)" + (": " + "; ".join(problems) if problems else ""))
            check_pod(server_image, work, mounts, a.k8s, a.compose, check)
    finally:
        for c in reversed(containers):
            c.close()
        mounts.unmount_all()
        if not a.keep:
            for d in ("stages", "containers", "context", "context-proxy"):
                remove_tree(os.path.join(work, d))
    log(f"logs: {work}/logs (RUN output), {work}/pdeface.log, {work}/nginx.log")
    failed = [w for ok, w in check.results if not ok]
    log(f"{len(check.results) - len(failed)} of {len(check.results)} checks passed")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
