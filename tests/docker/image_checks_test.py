"""The parts of docker/image_checks.py that read the deployment files: the k8s manifests'
cross-checks and the podman options it takes from docker/compose.yaml. The whole image check
(podman build and run) is scripts/image_rehearsal.sh, run by scripts/test.sh."""
import os
import sys
import tempfile
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.join(ROOT, "docker"))
import image_checks  # noqa: E402
import yaml  # noqa: E402


class Kubernetes(unittest.TestCase):
    K8S = os.path.join(ROOT, "docker/k8s")

    def test_the_manifests_agree(self):
        self.assertEqual(image_checks.k8s_problems(self.K8S), [])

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
            problems = " | ".join(image_checks.k8s_problems(d))
            self.assertIn("kustomization.yaml does not list", problems)
            self.assertIn("targets port web", problems)
            self.assertIn("scales no Deployment", problems)


class Compose(unittest.TestCase):
    def service(self, name):
        s = yaml.safe_load(open(os.path.join(ROOT, "docker/compose.yaml")))["services"][name]
        s["_name"] = name
        return s

    def test_the_server_runs_as_compose_says(self):
        args = image_checks.compose_run_args(self.service("pdeface"), "c", "net")
        joined = " ".join(args)
        for want in ("--network-alias pdeface", "--read-only --read-only-tmpfs=false", "--tmpfs /tmp",
                     "--cap-drop ALL", "--security-opt no-new-privileges", "--stop-signal SIGTERM",
                     "--stop-timeout 15", "--memory 1g", "--cpus 1.0", "--health-interval 10s",
                     "--health-retries 3", "--health-start-period 20s"):
            self.assertIn(want, joined)

    def test_the_edge_runs_as_compose_says(self):
        joined = " ".join(image_checks.compose_run_args(self.service("nginx"), "c", "net"))
        for want in ("--read-only", "--tmpfs /tmp", "--tmpfs /run", "--tmpfs /var/log/nginx"):
            self.assertIn(want, joined)
        self.assertNotIn("--cap-drop", joined)

    def test_durations(self):
        self.assertEqual(image_checks.seconds("1m30s"), 90)
        self.assertEqual(image_checks.seconds("15s"), 15)
        self.assertEqual(image_checks.seconds(3), 3)


if __name__ == "__main__":
    unittest.main()
