#!/usr/bin/env bash
# Builds the server image (docker/Dockerfile) and the proxy image (docker/nginx.Dockerfile)
# without a Docker engine and checks them: every instruction is carried out in Debian 12 roots
# made by debootstrap, then the images run as docker/compose.yaml runs them (their users,
# read-only roots, tmpfs) and are probed: HEALTHCHECK, models, a glb byte-identical to the host
# build's directly and through nginx, the web page's modules, the CLI, exit 0 on their stop
# signals. See docker/rehearse.py.
# usage: scripts/image_rehearsal.sh [--keep]     (root; network to Debian's archive and npm)
# Most of its time is the build stage (Debian packages, npm, and building the two binaries; the
# unit tests run on the host, not in the image); a rerun with nothing changed reuses the
# cached stages.
set -euo pipefail
cd "$(dirname "$0")/.."
exec python3 docker/rehearse.py --dockerfile docker/Dockerfile --context . --work build-image \
  --host-server build/server/pdeface-server "$@"
