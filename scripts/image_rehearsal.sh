#!/usr/bin/env bash
# Builds the server image from docker/Dockerfile without a Docker engine and checks it: every
# instruction is carried out in Debian 12 roots made by debootstrap, then the image is run as
# its user on a read-only root and probed (HEALTHCHECK, models, a glb byte-identical to the host
# build's, the web page and its three.js, SIGTERM exits 0). See docker/rehearse.py.
# usage: scripts/image_rehearsal.sh [--keep]     (root; network to Debian's archive and npm)
# Takes about 15 min on 2 cores: the build stage builds and unit-tests the release.
set -euo pipefail
cd "$(dirname "$0")/.."
exec python3 docker/rehearse.py --dockerfile docker/Dockerfile --context . --work build-image \
  --host-server build/server/pdeface-server "$@"
