#!/usr/bin/env bash
# Builds the server image (docker/Dockerfile) and the proxy image (docker/nginx.Dockerfile) with
# podman from a local Debian 12 base (debootstrap, `podman import`; no registry), runs them as
# docker/compose.yaml says (three replicas behind the nginx edge, read-only roots, tmpfs, users,
# healthcheck) and docker/k8s/deployment.yaml with `podman kube play`, and checks them:
# HEALTHCHECK, models, a glb byte-identical to the host build's directly and through nginx,
# the web page's modules, the CLI, exit 0 on the stop signals, the pod's probes. See
# docker/image_checks.py.
# usage: scripts/image_rehearsal.sh [--keep] [--rebuild-base] [--no-build]  (root; network to Debian's
#        archive and npm)
# Most of its time is the server image's build stage (Debian packages, npm, building the two
# binaries); podman's layer cache skips what has not changed since the last build on this
# machine, and the base images stay in podman's storage.
set -euo pipefail
cd "$(dirname "$0")/.."
exec python3 docker/image_checks.py --host-server build/server/pdeface-server "$@"
