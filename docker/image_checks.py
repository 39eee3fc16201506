#!/usr/bin/env python3
"""Builds docker/Dockerfile and docker/nginx.Dockerfile with podman (Debian 12's podman 4.3 /
buildah 1.28) from a local Debian 12 base image, runs them as docker/compose.yaml says and the
k8s Deployment with `podman kube play`, and checks them.

The base: `debootstrap --variant=minbase bookworm` from the host's Debian mirror, taken in with
`podman import` as localhost/debian:bookworm and localhost/debian:bookworm-slim (the latter
with Docker Hub's -slim dpkg excludes), so the Dockerfiles' `FROM debian:bookworm[-slim]`
resolve locally: no registry is asked (--pull=never). The bases stay in podman's storage
(/var/lib/containers/storage, the machine's, shared by every clone; images are immutable and
content-addressed, so a fresh clone reuses them safely); --rebuild-base makes them again.

Then, as compose.yaml runs them (its replicas, read-only root, tmpfs, user, cap_drop,
security_opt, stop signal and grace period, healthcheck) on a podman network of their own where
the name `pdeface` resolves to every replica (the CNI dnsname plugin, as compose's DNS does), the
checks: the HEALTHCHECK passes on every replica; the server is not root; its root is read-only
and its tmpfs writable; /readyz and the bundled models are served; a Draco glb is byte-identical
to the host build's reply, directly and through the nginx edge (published on loopback as compose
publishes it), and nginx spreads requests over all the replicas; the web page's whole module
graph is served; the CLI runs; /admin/ is closed at the edge; each image's STOPSIGNAL ends it
with exit code 0. Last, docker/k8s/deployment.yaml is played with `podman kube play` and its
pod checked as the kubelet would use it: runAsUser, read-only root and emptyDir, the startup,
readiness and liveness probes within their thresholds, the preStop command, SIGTERM within the
grace period; and the manifests are cross-checked (kustomization, Service, HPA).

What podman does not cover (the kubelet's part, done here by this script against the pod):
readiness and startup probes (podman 4.3 turns only the liveness probe into a healthcheck,
which needs systemd timers to run by itself), preStop hooks, Services, the HPA, rolling updates,
resource requests, and emptyDir's sizeLimit (the emptyDir is a podman volume). kube play makes a
pod per replica but publishes each containerPort on the host's 0.0.0.0, so the replicas collide
on 8080: the Deployment is played with one replica and no published port
(build-image/deployment.podman.yaml), the probes reaching the pod on its network.

usage: docker/image_checks.py [--rebuild-base] [--no-build] [--keep] [--host-server build/server/pdeface-server]
Needs root, podman, buildah, runc, containernetworking-plugins with dnsname, debootstrap, curl,
python3-yaml; network access to the Debian archive and the npm registry, as a build would.
"""
import argparse
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
os.environ.setdefault("CONTAINERS_CONF", os.path.join(ROOT, "docker/podman/containers.conf"))
PODMAN = ["podman", "--runtime", "runc", "--cgroup-manager", "cgroupfs"]
HOST_CA_DIR = "/usr/local/share/ca-certificates"
BASE = "localhost/debian:bookworm"
BASE_SLIM = "localhost/debian:bookworm-slim"
SERVER_IMAGE = "localhost/pdeface:latest"
PROXY_IMAGE = "localhost/pdeface-nginx:latest"
FACE = "/v1/face?aus=AU1:0.6,AU12:0.8&format=glb&compression=draco"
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


def log(msg):
    print(f"image_checks: {msg}", flush=True)


def fail(msg):
    print(f"image_checks: FAILED: {msg}", file=sys.stderr, flush=True)
    sys.exit(1)


def podman(*args, check=True, capture=True, timeout=None):
    r = subprocess.run([*PODMAN, *args], capture_output=capture, text=True, timeout=timeout)
    if check and r.returncode != 0:
        fail(f"podman {' '.join(args)}: exit {r.returncode}: {(r.stderr or '').strip()[-2000:]}")
    return r


def debian_mirror():
    """The Debian mirror this machine's apt uses (deb822 or one-line sources)."""
    for path in ["/etc/apt/sources.list"] + sorted(
            os.path.join("/etc/apt/sources.list.d", f) for f in os.listdir("/etc/apt/sources.list.d")
            if f.endswith((".sources", ".list"))):
        if not os.path.exists(path):
            continue
        text = open(path, encoding="utf-8", errors="replace").read()
        for m in re.finditer(r"^\s*(?:URIs:\s*(\S+)|deb\s+(?:\[[^\]]*\]\s+)?(\S+)\s+bookworm\s)", text, re.M):
            uri = m.group(1) or m.group(2)
            if "security" not in uri:
                return uri
    return "http://deb.debian.org/debian"


def make_bases():
    """debootstrap minbase bookworm, imported twice: as is, and with the -slim excludes."""
    mirror = debian_mirror()
    t0 = time.time()
    with tempfile.TemporaryDirectory(prefix="pdeface-base-", dir="/var/tmp") as tmp:
        root = os.path.join(tmp, "root")
        log(f"debootstrap --variant=minbase bookworm from {mirror} (kept as {BASE}, {BASE_SLIM})")
        r = subprocess.run(["debootstrap", "--variant=minbase", "bookworm", root, mirror],
                           capture_output=True, text=True)
        if r.returncode != 0:
            fail(f"debootstrap: exit {r.returncode}: {r.stdout[-2000:]}{r.stderr[-2000:]}")
        subprocess.run(["chroot", root, "apt-get", "clean"], check=True)
        if os.path.exists(os.path.join(root, "etc/apt/sources.list")):
            os.remove(os.path.join(root, "etc/apt/sources.list"))
        with open(os.path.join(root, "etc/apt/sources.list.d/debian.sources"), "w") as f:
            f.write(f"Types: deb\nURIs: {mirror}\nSuites: bookworm bookworm-updates\nComponents: main\n"
                    "Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg\n\n"
                    f"Types: deb\nURIs: {mirror}-security\nSuites: bookworm-security\nComponents: main\n"
                    "Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg\n")
        with open(os.path.join(root, "etc/apt/apt.conf.d/docker-clean"), "w") as f:
            f.write(DOCKER_CLEAN)
        for d in ("var/lib/apt/lists", "var/cache/apt/archives"):
            subprocess.run(f"find {root}/{d} -maxdepth 1 -type f -delete", shell=True, check=True)
        changes = ["--change", 'CMD ["bash"]', "--change",
                   "ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin"]
        tar = subprocess.Popen(["tar", "-C", root, "--numeric-owner", "-c", "."], stdout=subprocess.PIPE)
        subprocess.run([*PODMAN, "import", *changes, "-", BASE], stdin=tar.stdout, check=True,
                       stdout=subprocess.DEVNULL)
        tar.wait()
        with open(os.path.join(root, "etc/dpkg/dpkg.cfg.d/docker-slim"), "w") as f:
            f.write(SLIM_DPKG_EXCLUDES)
        for d in ("usr/share/man", "usr/share/info", "usr/share/locale", "usr/share/groff", "usr/share/lintian"):
            subprocess.run(f"rm -rf {root}/{d}/*", shell=True, check=True)
        subprocess.run(f"find {root}/usr/share/doc -type f ! -name copyright -delete; "
                       f"find {root}/usr/share/doc -type l -delete", shell=True, check=True)
        tar = subprocess.Popen(["tar", "-C", root, "--numeric-owner", "-c", "."], stdout=subprocess.PIPE)
        subprocess.run([*PODMAN, "import", *changes, "-", BASE_SLIM], stdin=tar.stdout, check=True,
                       stdout=subprocess.DEVNULL)
        tar.wait()
    log(f"base images made in {time.time() - t0:.0f} s")


def build(dockerfile, tag):
    """podman build (buildah, chroot isolation) of the repository as the context, Docker image
    format (it keeps HEALTHCHECK and STOPSIGNAL), its layers cached in podman's storage."""
    t0 = time.time()
    args = ["build", "--isolation", "chroot", "--pull=never", "--format", "docker", "--layers",
            "-f", dockerfile, "--ignorefile", dockerfile + ".dockerignore", "-t", tag]
    if os.path.isdir(HOST_CA_DIR) and os.listdir(HOST_CA_DIR):
        # The build host's own certificate authorities (a TLS-inspecting proxy to the npm
        # registry, say), as a build daemon configured for that host would trust them: present
        # during RUN (update-ca-certificates adds them to the stage's bundle), never COPYed.
        args += ["-v", f"{HOST_CA_DIR}:{HOST_CA_DIR}:ro"]
    log_path = os.path.join(ROOT, "build-image", os.path.basename(dockerfile) + ".build.log")
    os.makedirs(os.path.dirname(log_path), exist_ok=True)
    with open(log_path, "w") as out:
        rc = subprocess.run([*PODMAN, *args, ROOT], stdout=out, stderr=subprocess.STDOUT).returncode
    if rc != 0:
        sys.stderr.write("".join(open(log_path, errors="replace").readlines()[-60:]))
        fail(f"podman build -f {dockerfile}: exit {rc} (whole output in {log_path})")
    size = podman("image", "inspect", "--format", "{{.Size}}", tag).stdout.strip()
    log(f"built {tag} from {dockerfile} in {time.time() - t0:.0f} s ({int(size) / 2**20:.0f} MiB; "
        f"output in {log_path})")
    return json.loads(podman("image", "inspect", tag).stdout)[0]


class Checks:
    def __init__(self):
        self.results = []

    def __call__(self, ok, what):
        self.results.append((bool(ok), what))
        log(f"  {'ok    ' if ok else 'FAILED'} {what}")
        return ok


def curl(url, out=None, timeout=30):
    """The status code of GET url from the host ('000' if none)."""
    r = subprocess.run(["curl", "-sS", "--max-time", str(timeout), "-o", out or "/dev/null", "-w", "%{http_code}",
                        url], capture_output=True, text=True)
    return r.stdout.strip() or "000"


def inspect(name):
    return json.loads(podman("inspect", name).stdout)[0]


def address(name, network):
    nets = inspect(name)["NetworkSettings"]["Networks"]
    return nets[network]["IPAddress"] if network in nets else next(iter(nets.values()))["IPAddress"]


def process_uid(name):
    pid = inspect(name)["State"]["Pid"]
    if not pid:
        return "?"
    status = open(f"/proc/{pid}/status").read()
    return next((l.split()[1] for l in status.splitlines() if l.startswith("Uid:")), "?")


def read_only_root(name):
    """Whether root itself, in the container, cannot write to its root file system (EROFS, not
    a permission error)."""
    r = podman("exec", "--user", "0", name, "/bin/sh", "-c", "touch /.rw-probe", check=False)
    return r.returncode != 0 and "Read-only file system" in r.stderr + r.stdout


def seconds(v):
    """A compose / Docker duration ('10s', '1m30s', 15) in seconds."""
    if isinstance(v, (int, float)):
        return float(v)
    total = 0.0
    for n, unit in re.findall(r"([\d.]+)(ms|s|m|h)", v):
        total += float(n) * {"ms": 0.001, "s": 1, "m": 60, "h": 3600}[unit]
    return total


def compose_run_args(service, name, network):
    """podman run's options for one compose service (what compose.yaml says, not more)."""
    args = ["--name", name, "--network", network, "--network-alias", service["_name"], "--ulimit", "host"]
    if service.get("read_only"):
        args += ["--read-only", "--read-only-tmpfs=false"]
    for t in service.get("tmpfs", []):
        args += ["--tmpfs", t]
    for c in service.get("cap_drop", []):
        args += ["--cap-drop", c]
    for o in service.get("security_opt", []):
        args += ["--security-opt", o.replace(":true", "")]
    if "stop_signal" in service:
        args += ["--stop-signal", service["stop_signal"]]
    if "stop_grace_period" in service:
        args += ["--stop-timeout", str(int(seconds(service["stop_grace_period"])))]
    for k, v in (service.get("environment") or {}).items():
        # ${VAR:-default} as compose substitutes it from the environment
        m = re.fullmatch(r"\$\{(\w+):-(.*)\}", str(v))
        args += ["-e", f"{k}={os.environ.get(m.group(1)) or m.group(2) if m else v}"]
    limits = service.get("deploy", {}).get("resources", {}).get("limits", {})
    if "memory" in limits:
        args += ["--memory", limits["memory"]]
    if "cpus" in limits:
        args += ["--cpus", str(limits["cpus"])]
    hc = service.get("healthcheck")
    if hc:
        test = hc["test"]
        args += ["--health-cmd", json.dumps(test[1:]) if test[0] == "CMD" else test[1],
                 "--health-interval", hc.get("interval", "30s"), "--health-timeout", hc.get("timeout", "30s"),
                 "--health-retries", str(hc.get("retries", 3)), "--health-start-period", hc.get("start_period", "0s")]
    return args


def wait_healthy(name, hc, check):
    """The healthcheck run as the engine runs it (`podman healthcheck run`, once per interval
    here: podman's own timer needs systemd), within start_period + retries x interval."""
    t0 = time.time()
    deadline = t0 + seconds(hc["start_period"]) + hc["retries"] * seconds(hc["interval"])
    while time.time() < deadline:
        r = podman("healthcheck", "run", name, check=False)
        if r.returncode == 0:
            return True, time.time() - t0
        if not inspect(name)["State"]["Running"]:
            break
        time.sleep(0.5)
    return False, time.time() - t0


def module_graph(base, index, work):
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
        if curl(base + path, scratch) != "200":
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


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def host_reply(host_server, work):
    """The same request to the host's build of pdeface-server, on loopback."""
    port = free_port()
    ref = os.path.join(work, "host.glb")
    srv = subprocess.Popen([host_server, "--port", str(port), "--web-root", ""], stdout=subprocess.DEVNULL,
                           stderr=open(os.path.join(work, "host-server.log"), "w"))
    try:
        for _ in range(300):
            if curl(f"http://127.0.0.1:{port}{FACE}", ref, timeout=5) == "200":
                return open(ref, "rb").read()
            time.sleep(0.1)
        return None
    finally:
        srv.terminate()
        srv.wait()


def stop_exit_code(name, timeout):
    """podman stop (the container's stop signal, then SIGKILL after timeout): its exit code."""
    podman("stop", "-t", str(int(timeout)), name, check=False, timeout=timeout + 30)
    return inspect(name)["State"]["ExitCode"]


def check_compose(compose_path, server_image, proxy_image, host_server, work, prefix, network, check):
    import yaml  # python3-yaml (scripts/packages.d/docker.txt)
    compose = yaml.safe_load(open(compose_path))
    services = compose["services"]
    for n, s in services.items():
        s["_name"] = n
    server, edge = services["pdeface"], services["nginx"]
    replicas = [f"{prefix}-pdeface-{i + 1}" for i in range(server.get("deploy", {}).get("replicas", 1))]
    hc = server_image.get("Healthcheck") or server_image["Config"].get("Healthcheck")
    check(hc and hc.get("Test"), "the server image has a HEALTHCHECK")
    chc = server["healthcheck"]
    check(hc and hc["Test"][1:] == chc["test"][1:],
          "compose's healthcheck is the image's HEALTHCHECK command")
    for name in replicas:
        podman("run", "-d", *compose_run_args(server, name, network), server_image["RepoTags"][0])
    times = []
    for name in replicas:
        ok, t = wait_healthy(name, chc, check)
        times.append(t if ok else None)
    check(all(t is not None for t in times), f"HEALTHCHECK passes on all {len(replicas)} replicas "
          f"({', '.join(f'{t:.1f} s' if t is not None else 'never' for t in times)} after start)")
    first = replicas[0]
    user = server_image["Config"].get("User", "")
    uid = user.split(":")[0]
    running = process_uid(first)
    check(uid not in ("", "0", "root") and running == uid, f"runs as the image's user ({running}, not root)")
    ro = read_only_root(first)
    tmp = podman("exec", first, "/bin/sh", "-c", "touch /tmp/x && rm /tmp/x", check=False).returncode
    check(ro and tmp == 0, f"the root is read-only (touch / as root: EROFS) and /tmp a writable tmpfs")
    base = f"http://{address(first, network)}:8080"
    check(curl(base + "/readyz") == "200", "GET /readyz is 200")
    models_path = os.path.join(work, "models.json")
    check(curl(base + "/v1/models", models_path) == "200", "GET /v1/models is 200")
    models = json.load(open(models_path)) if os.path.exists(models_path) else {}
    ids = [m["id"] for m in models.get("models", [])]
    check({"ict-hifi", "ict-thesis"} <= set(ids), f"the bundled models are served ({', '.join(ids)})")
    image_glb = os.path.join(work, "image-face.glb")
    check(curl(base + FACE, image_glb) == "200", f"GET {FACE} is 200")
    glb = open(image_glb, "rb").read() if os.path.exists(image_glb) else b""
    index = os.path.join(work, "index.html")
    check(curl(base + "/", index) == "200" and b"three" in open(index, "rb").read(), "GET / serves the web page")
    served, missing = module_graph(base, index, work)
    check(len(served) > 10 and not missing, f"every module the page imports, through its import map, and the Draco "
          f"decoder files are served ({len(served)} files" + (f"; missing {', '.join(missing)})" if missing else ")"))
    if host_server:
        ref = host_reply(host_server, work)
        check(ref is not None and ref == glb, f"the glb is byte-identical to the host build's reply ({len(glb):,} B)")
    cli = podman("exec", first, "/usr/local/bin/pdeface", "--help", check=False).returncode
    check(cli == 0, f"the pdeface CLI in the image runs (pdeface --help: exit {cli})")

    # The edge, as compose runs it: once the replicas are healthy, published on loopback.
    edge_name = f"{prefix}-nginx"
    port = free_port()
    published = [p.replace("127.0.0.1:8080:", f"127.0.0.1:{port}:") for p in edge.get("ports", [])]
    podman("run", "-d", *compose_run_args(edge, edge_name, network), *sum((["-p", p] for p in published), []),
           proxy_image["RepoTags"][0])
    edge_base = f"http://127.0.0.1:{port}"
    code = "000"
    for _ in range(100):  # nginx has no HEALTHCHECK: wait for it to answer
        code = curl(edge_base + "/healthz", timeout=5)
        if code == "200" or not inspect(edge_name)["State"]["Running"]:
            break
        time.sleep(0.2)
    check(code == "200", f"nginx: GET /healthz through the edge on {published[0] if published else '?'} is 200 "
          f"(got {code})")
    via = image_glb + ".via-nginx"
    check(curl(edge_base + FACE, via) == "200" and open(via, "rb").read() == glb,
          "nginx: the glb through the edge is byte-identical to the server's")
    # nginx takes a replica out for fail_timeout (5 s) after one failed attempt (one still
    # starting, say): up to four rounds of 30 requests, 6 s apart, until each replica has had some.
    for round_ in range(4):
        if round_:
            time.sleep(6)
        for _ in range(30):
            curl(edge_base + "/v1/models", timeout=10)
        hits = [podman("logs", r, check=False).stdout.count('"GET /v1/models') for r in replicas]
        if all(h > 0 for h in hits):
            break
    check(all(h > 0 for h in hits), f"nginx: `pdeface` resolves to every replica and requests reach each "
          f"({' + '.join(map(str, hits))} of {30 * (round_ + 1)} GET /v1/models)")
    check(curl(edge_base + "/admin/reload") == "404", "nginx: /admin/ is not exposed (404)")
    code = stop_exit_code(edge_name, 10)
    check(code == 0, f"nginx: {proxy_image['Config'].get('StopSignal')} stops it with exit code 0 (got {code})")
    grace = seconds(server.get("stop_grace_period", "10s"))
    codes = [stop_exit_code(r, grace) for r in replicas]
    check(all(c == 0 for c in codes), f"{server_image['Config'].get('StopSignal')} stops every replica with exit "
          f"code 0 within {grace:.0f} s (got {', '.join(map(str, codes))})")
    return network


def k8s_documents(directory):
    import yaml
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
        declared = {x for d in targets for c in d["spec"]["template"]["spec"]["containers"]
                    for p in c.get("ports", []) for x in (p.get("name"), p.get("containerPort"))}
        for port in svc["spec"].get("ports", []):
            if port.get("targetPort") not in declared:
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


def check_kube(k8s_dir, compose_path, network, check):
    """docker/k8s/deployment.yaml through `podman kube play`, then probed as the kubelet would."""
    import yaml
    problems = k8s_problems(k8s_dir)
    check(not problems, "k8s: the manifests agree (kustomization, Service selector and port, HPA target and CPU "
                        "request)" + (": " + "; ".join(problems) if problems else ""))
    deployment = next(d for _, d in k8s_documents(k8s_dir) if d.get("kind") == "Deployment")
    pod = deployment["spec"]["template"]["spec"]
    c = pod["containers"][0]
    compose_image = yaml.safe_load(open(compose_path))["services"]["pdeface"]["image"]
    check(compose_image == c["image"], f"k8s: the Deployment runs the image compose builds ({c['image']})")
    # podman 4.3's kube play publishes every containerPort on the host's 0.0.0.0 (so the
    # replicas collide on 8080, as would anything else serving 8080 on the machine) and makes
    # one pod per replica: play the Deployment with one replica and no published port. The
    # probes, which name the port, are resolved from the manifest itself below.
    played = json.loads(json.dumps(deployment))
    played["spec"]["replicas"] = 1
    for pc in played["spec"]["template"]["spec"]["containers"]:
        pc.pop("ports", None)
        for kind in ("startupProbe", "readinessProbe", "livenessProbe"):
            get = pc.get(kind, {}).get("httpGet")
            if get and not isinstance(get["port"], int):
                get["port"] = {p.get("name"): p["containerPort"] for p in c.get("ports", [])}[get["port"]]
    manifest = os.path.join(ROOT, "build-image", "deployment.podman.yaml")
    with open(manifest, "w") as f:
        f.write("# docker/k8s/deployment.yaml as docker/image_checks.py plays it: 1 replica, no ports\n")
        yaml.safe_dump(played, f, sort_keys=False)
    r = podman("kube", "play", "--network", network, manifest, check=False)
    if not check(r.returncode == 0, f"k8s: podman kube play of docker/k8s/deployment.yaml's Deployment (1 replica, "
                 f"no host port; exit {r.returncode}" + (f": {r.stderr.strip()[-300:]}" if r.returncode else "") + ")"):
        podman("kube", "down", manifest, check=False)
        return
    try:
        names = podman("ps", "--format", "{{.Names}}", check=False).stdout.split()
        name = next((n for n in names if n.startswith(f"{deployment['metadata']['name']}-pod")
                     and n.endswith(f"-{c['name']}")), f"{deployment['metadata']['name']}-pod-0-{c['name']}")
        info = inspect(name)
        security = {**pod.get("securityContext", {}), **c.get("securityContext", {})}
        uid = str(security.get("runAsUser", ""))
        ip = address(name, network)
        ports = {p.get("name"): p["containerPort"] for p in c.get("ports", [])}

        def probe(kind, attempts):
            """Passes within `attempts` tries, one every periodSeconds, as the kubelet polls."""
            p = c[kind]
            get = p["httpGet"]
            port = ports.get(get["port"], get["port"])
            t0, code = time.time(), "000"
            for attempt in range(attempts):
                if attempt:
                    time.sleep(p.get("periodSeconds", 10))
                code = curl(f"http://{ip}:{port}{get['path']}", timeout=p.get("timeoutSeconds", 1))
                if 200 <= int(code) < 400:
                    return check(True, f"k8s: {kind} GET {get['path']} on port {get['port']} passes "
                                       f"(try {attempt + 1}, {time.time() - t0:.1f} s)")
            return check(False, f"k8s: {kind} GET {get['path']} passes within {attempts} tries (last: {code})")

        # The kubelet runs the startup probe first, and the others once it has passed.
        if "startupProbe" in c:
            probe("startupProbe", c["startupProbe"].get("failureThreshold", 3))
        if "readinessProbe" in c:
            probe("readinessProbe", max(1, int(60 / c["readinessProbe"].get("periodSeconds", 10))))
        if "livenessProbe" in c:
            probe("livenessProbe", c["livenessProbe"].get("failureThreshold", 3))
        running = process_uid(name)
        check(running == uid and (not security.get("runAsNonRoot") or uid != "0"),
              f"k8s: kube play runs it as runAsUser {uid} (process uid {running}), and runAsNonRoot holds")
        mounts = {m["Destination"]: m for m in info.get("Mounts", [])}
        tmp_dirs = [m["mountPath"] for m in c.get("volumeMounts", [])]
        ro = read_only_root(name)
        writable = all(podman("exec", name, "/bin/sh", "-c", f"touch {d}/x && rm {d}/x", check=False).returncode == 0
                       for d in tmp_dirs)
        check(info["HostConfig"].get("ReadonlyRootfs") == security.get("readOnlyRootFilesystem", False)
              and ro and writable and all(d in mounts for d in tmp_dirs),
              f"k8s: read-only root and the emptyDir {', '.join(tmp_dirs)} writable, as the manifest says")
        args = info["Config"].get("Cmd") or []
        check(args == c.get("args"), f"k8s: the container runs the manifest's args ({' '.join(args)})")
        grace = pod.get("terminationGracePeriodSeconds", 30)
        t0 = time.time()
        pre_stop = c.get("lifecycle", {}).get("preStop", {}).get("exec", {}).get("command")
        if pre_stop:
            # podman does not run lifecycle hooks: run it as the kubelet does, before SIGTERM.
            rc = podman("exec", name, *pre_stop, check=False, timeout=grace).returncode
            check(rc == 0, f"k8s: preStop {' '.join(pre_stop)} runs in the image (exit {rc}, "
                           f"{time.time() - t0:.1f} s)")
        left = max(1, int(grace - (time.time() - t0)))
        code = stop_exit_code(name, left)
        check(code == 0, f"k8s: SIGTERM ends it with exit code 0 within terminationGracePeriodSeconds "
                         f"({grace} s; got {code})")
    finally:
        podman("kube", "down", manifest, check=False)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dockerfile", default="docker/Dockerfile")
    ap.add_argument("--proxy-dockerfile", default="docker/nginx.Dockerfile")
    ap.add_argument("--compose", default="docker/compose.yaml")
    ap.add_argument("--k8s", default="docker/k8s")
    ap.add_argument("--host-server", default="build/server/pdeface-server",
                    help="a pdeface-server built on the host, whose reply the image's must equal ('' to skip)")
    ap.add_argument("--rebuild-base", action="store_true", help="debootstrap the base images again")
    ap.add_argument("--keep", action="store_true", help="leave the containers and network (stopped)")
    ap.add_argument("--no-build", action="store_true", help="check the images built last time, as they are")
    a = ap.parse_args()
    if os.geteuid() != 0:
        print("image_checks: needs root (podman's storage and networks)", file=sys.stderr)
        sys.exit(77)
    for tool in ("podman", "runc", "debootstrap", "curl"):
        if not shutil.which(tool):
            print(f"image_checks: {tool} is missing (scripts/setup.sh installs it)", file=sys.stderr)
            sys.exit(77)
    os.chdir(ROOT)
    work = os.path.join(ROOT, "build-image")
    os.makedirs(work, exist_ok=True)
    host_server = os.path.abspath(a.host_server) if a.host_server and os.path.exists(a.host_server) else ""
    have_bases = all(podman("image", "exists", b, check=False).returncode == 0 for b in (BASE, BASE_SLIM))
    if a.rebuild_base or not have_bases:
        make_bases()
    else:
        created = podman("image", "inspect", "--format", "{{.Created}}", BASE).stdout.strip()
        log(f"base images {BASE}, {BASE_SLIM} reused from podman's storage (made {created}; "
            "--rebuild-base to debootstrap again)")
    if a.no_build:
        server_image, proxy_image = (json.loads(podman("image", "inspect", i).stdout)[0] for i in (SERVER_IMAGE, PROXY_IMAGE))
        log(f"--no-build: checking {SERVER_IMAGE} ({server_image['Created']}) and {PROXY_IMAGE} as they are")
    else:
        server_image = build(a.dockerfile, SERVER_IMAGE)
        proxy_image = build(a.proxy_dockerfile, PROXY_IMAGE)
    check = Checks()
    prefix = f"pdeface-check-{os.getpid()}"
    network = f"{prefix}-net"
    podman("network", "create", network)
    try:
        check_compose(a.compose, server_image, proxy_image, host_server, work, prefix, network, check)
        check_kube(a.k8s, a.compose, network, check)
    finally:
        if not a.keep:
            names = podman("ps", "-a", "--filter", f"name={prefix}", "--format", "{{.Names}}", check=False).stdout.split()
            if names:
                podman("rm", "-f", "-t", "0", *names, check=False)
            podman("network", "rm", "-f", network, check=False)
    failed = [w for ok, w in check.results if not ok]
    log(f"{len(check.results) - len(failed)} of {len(check.results)} checks passed")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
