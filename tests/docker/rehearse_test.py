"""The parts of docker/rehearse.py that decide what goes into an image: the Dockerfile reader,
.dockerignore matching (Docker's rules, '!' re-inclusion and '**' included), the build context
it sends, the stage cache key, compose.yaml's settings, and the k8s manifests' cross-checks and
pod spec. The whole rehearsal (build and run)
is scripts/image_rehearsal.sh, run by scripts/test.sh."""
import hashlib
import os
import sys
import tempfile
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "docker"))
import rehearse  # noqa: E402


class Dockerignore(unittest.TestCase):
    def test_patterns_follow_dockers_rules(self):
        p = [".git", "build", "build-*", "**/node_modules", "artifacts", "*.tmp.*"]
        for path, want in [(".git", True), (".git/HEAD", True), ("build/x.o", True), ("build-asan", True),
                           ("buildx", False), ("node_modules", True), ("clients/web/node_modules/three/a.js", True),
                           ("a.tmp.b", True), ("src/a.tmp.b", False),  # patterns are anchored at the root
                           ("clients/web/index.html", False), ("docker/Dockerfile", False)]:
            self.assertEqual(rehearse.ignored(path, p), want, path)

    def test_a_later_negation_reincludes(self):
        p = ["*", "!docker/nginx.conf"]
        self.assertTrue(rehearse.ignored("README.md", p))
        self.assertTrue(rehearse.ignored("docker/Dockerfile", p))
        self.assertFalse(rehearse.ignored("docker/nginx.conf", p))
        self.assertTrue(rehearse.may_reinclude("docker", p))
        self.assertFalse(rehearse.may_reinclude("models", p))

    def test_context_holds_exactly_what_is_not_ignored(self):
        with tempfile.TemporaryDirectory() as src, tempfile.TemporaryDirectory() as out:
            for rel in ["a.txt", "docker/nginx.conf", "docker/Dockerfile", "web/node_modules/x.js", "web/i.html"]:
                os.makedirs(os.path.join(src, os.path.dirname(rel)), exist_ok=True)
                open(os.path.join(src, rel), "w").write(rel)
            rehearse.filtered_context(src, ["**/node_modules", "docker/Dockerfile"], out)
            got = sorted(os.path.relpath(os.path.join(d, f), out) for d, _, fs in os.walk(out) for f in fs)
            self.assertEqual(got, ["a.txt", "docker/nginx.conf", "web/i.html"])


class DockerfileReader(unittest.TestCase):
    def test_the_server_dockerfile(self):
        stages = rehearse.parse_dockerfile(os.path.join(ROOT, "docker/Dockerfile"))
        self.assertEqual([(s["name"], s["base"]) for s in stages],
                         [("build", "debian:bookworm"), ("runtime", "debian:bookworm-slim")])
        ops = [op for op, _, _ in stages[1]["instructions"]]
        for op in ["COPY", "RUN", "USER", "ENTRYPOINT", "CMD", "HEALTHCHECK", "STOPSIGNAL"]:
            self.assertIn(op, ops)
        # Continued lines are one instruction; comments inside them are dropped.
        runs = [args for op, args, _ in stages[0]["instructions"] if op == "RUN"]
        self.assertTrue(any("setup.sh --image" in r for r in runs), runs)
        self.assertTrue(any("ldd build/server/pdeface-server" in r and "strip" in r for r in runs), runs)
        self.assertFalse(any("#" in r.split("'")[0] for r in runs))

    def test_continuations_and_comments(self):
        with tempfile.NamedTemporaryFile("w", suffix=".Dockerfile", delete=False) as f:
            f.write("# c\nFROM debian:bookworm AS a\nRUN echo 1 \\\n# inside\n && echo 2\nFROM debian:bookworm-slim\n"
                    'CMD ["x", "y"]\n')
        try:
            stages = rehearse.parse_dockerfile(f.name)
        finally:
            os.remove(f.name)
        self.assertEqual(stages[0]["instructions"], [("RUN", "echo 1  && echo 2", 3)])
        self.assertEqual(stages[1]["name"], "1")
        self.assertEqual(rehearse.exec_form(stages[1]["instructions"][0][1], "t"), ["x", "y"])


class StageKey(unittest.TestCase):
    def test_the_key_changes_with_what_is_copied(self):
        with tempfile.TemporaryDirectory() as lower, tempfile.TemporaryDirectory() as ctx:
            open(os.path.join(lower, ".rehearse-complete"), "w").close()
            open(os.path.join(ctx, "f"), "w").write("one")
            spec = {"base": "debian:bookworm", "instructions": [("COPY", ". .", 1), ("RUN", "make", 2)]}
            k1 = rehearse.stage_key(spec, lower, ctx, {})
            self.assertEqual(k1, rehearse.stage_key(spec, lower, ctx, {}))
            open(os.path.join(ctx, "f"), "w").write("two")
            self.assertNotEqual(k1, rehearse.stage_key(spec, lower, ctx, {}))
            other = {"base": "debian:bookworm", "instructions": [("COPY", ". .", 1), ("RUN", "make -j2", 2)]}
            self.assertNotEqual(rehearse.stage_key(spec, lower, ctx, {}), rehearse.stage_key(other, lower, ctx, {}))

    def test_tree_digest_sees_modes(self):
        with tempfile.TemporaryDirectory() as d:
            open(os.path.join(d, "s"), "w").write("x")
            a = hashlib.sha256()
            rehearse.tree_digest(d, a)
            os.chmod(os.path.join(d, "s"), 0o755)
            b = hashlib.sha256()
            rehearse.tree_digest(d, b)
            self.assertNotEqual(a.hexdigest(), b.hexdigest())


class Compose(unittest.TestCase):
    def test_services_settings(self):
        compose = os.path.join(ROOT, "docker/compose.yaml")
        self.assertEqual(rehearse.compose_service(compose, "pdeface"), {"read_only": True, "tmpfs": ["/tmp"]})
        self.assertEqual(rehearse.compose_service(compose, "nginx"),
                         {"read_only": True, "tmpfs": ["/tmp", "/run", "/var/log/nginx"]})


class Kubernetes(unittest.TestCase):
    K8S = os.path.join(ROOT, "docker/k8s")

    def test_the_manifests_agree(self):
        self.assertEqual(rehearse.k8s_problems(self.K8S), [])

    def test_disagreements_are_found(self):
        with tempfile.TemporaryDirectory() as d:
            for name in os.listdir(self.K8S):
                text = open(os.path.join(self.K8S, name)).read()
                if name == "service.yaml":
                    text = text.replace("targetPort: http", "targetPort: web")
                if name == "hpa.yaml":
                    text = text.replace("name: pdeface\n  minReplicas", "name: pdeface-old\n  minReplicas")
                open(os.path.join(d, name), "w").write(text)
            open(os.path.join(d, "extra.yaml"), "w").write("apiVersion: v1\nkind: ConfigMap\nmetadata: {name: x}\n")
            problems = " | ".join(rehearse.k8s_problems(d))
            self.assertIn("kustomization.yaml does not list", problems)
            self.assertIn("targets port web", problems)
            self.assertIn("scales no Deployment", problems)

    def test_the_pod_as_the_kubelet_runs_it(self):
        pod = rehearse.pod_container(self.K8S)
        self.assertEqual(pod["user"], "10001:10001")
        self.assertTrue(pod["run_as_non_root"])
        self.assertEqual(pod["service"], {"read_only": True, "tmpfs": ["/tmp"]})
        self.assertEqual(pod["probes"]["readinessProbe"]["httpGet"]["path"], "/readyz")
        self.assertEqual(pod["ports"]["http"], 8080)


if __name__ == "__main__":
    unittest.main()
