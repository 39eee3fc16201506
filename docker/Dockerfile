# pdeface-server image: Debian 12 (bookworm), multi-stage, runs as a non-root user.
#
#   docker build -f docker/Dockerfile -t pdeface:latest .      # from the repository root
#   docker run --rm -p 127.0.0.1:8080:8080 pdeface:latest
#
# The build stage runs `scripts/setup.sh --image` (the package lists in setup.sh and
# scripts/packages.d/server.txt are the one source of truth; no test, benchmark or fuzzing
# tools), which builds only the release's two binaries (pdeface-server, pdeface), no tests:
# the unit tests run on the host (scripts/test.sh), and the image rehearsal checks that the
# image's server replies byte for byte as the host build does. The runtime stage holds the
# server, the bundled models and the web front-end with its one npm dependency (three.js: its
# build/ and examples/, not its sources), plus only the shared libraries the two binaries link.
#
# scripts/image_rehearsal.sh builds this file with podman (from a local debootstrap base) and
# checks the image as compose.yaml and k8s/ run it (docker/image_checks.py).

FROM debian:bookworm AS build
ENV DEBIAN_FRONTEND=noninteractive
# setup.sh needs only these to start; it installs everything else it lists.
# apt keeps what it downloads (the base's docker-clean would delete it), in the cache mount.
RUN --mount=type=cache,id=pdeface-apt,target=/var/cache/apt,sharing=locked \
    rm -f /etc/apt/apt.conf.d/docker-clean \
 && echo 'Binary::apt::APT::Keep-Downloaded-Packages "true";' > /etc/apt/apt.conf.d/keep-cache \
 && apt-get update -q \
 && apt-get install -y -q --no-install-recommends ca-certificates git \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
# Cache mounts (BuildKit's and buildah's syntax; they are not layers, nothing of them is in the
# image): apt's downloaded packages, npm's cache and ccache's objects stay on the build host
# between builds, so a rebuild after a source change downloads nothing again and recompiles
# only what changed (setup.sh --image installs ccache, scripts/packages.d/build.txt; the
# objects are keyed relative to /src, scripts/cmake_configure.sh).
RUN --mount=type=cache,id=pdeface-apt,target=/var/cache/apt,sharing=locked \
    --mount=type=cache,id=pdeface-npm,target=/root/.npm \
    --mount=type=cache,id=pdeface-ccache,target=/root/.cache/ccache \
    scripts/setup.sh --image
# The Debian packages that own the shared libraries of the binaries (pdeface-espeak, the speech
# helper of POST /v1/speak, brings libespeak-ng1 and its voices, espeak-ng-data): the runtime stage
# installs these. (ldd may print /lib paths that dpkg registered under /usr/lib, or a symlink:
# try each.)
RUN for f in $(ldd build/server/pdeface-server build/server/pdeface-espeak build/cli/pdeface | awk '/=> \//{print $3}'); do \
      dpkg -S "$f" 2>/dev/null || dpkg -S "/usr$f" 2>/dev/null || dpkg -S "$(readlink -f "$f")"; \
    done | cut -d: -f1 | sort -u > /runtime-packages.txt \
 && mkdir -p /out/bin /out/share/pdeface/proto /out/share/pdeface/clients \
 && cp build/server/pdeface-server build/server/pdeface-espeak build/cli/pdeface /out/bin/ \
 && strip --strip-unneeded /out/bin/pdeface-server /out/bin/pdeface-espeak /out/bin/pdeface \
 && cp -r models /out/share/pdeface/models \
 && cp proto/openapi.yaml /out/share/pdeface/proto/ \
 && cp -r clients/web /out/share/pdeface/clients/web \
 && rm -rf /out/share/pdeface/clients/web/package.json /out/share/pdeface/clients/web/package-lock.json \
           /out/share/pdeface/clients/web/node_modules/three/src

FROM debian:bookworm-slim AS runtime
ENV DEBIAN_FRONTEND=noninteractive
COPY --from=build /runtime-packages.txt /tmp/runtime-packages.txt
RUN apt-get update -q \
 && xargs -a /tmp/runtime-packages.txt apt-get install -y -q --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt \
 && groupadd --system --gid 10001 pdeface \
 && useradd --system --uid 10001 --gid pdeface --no-create-home --home-dir /nonexistent \
            --shell /usr/sbin/nologin pdeface
COPY --from=build /out/bin/ /usr/local/bin/
COPY --from=build /out/share/pdeface/ /usr/local/share/pdeface/
USER 10001:10001
WORKDIR /usr/local/share/pdeface
EXPOSE 8080
# Inside a container the server must listen beyond loopback (its default is 127.0.0.1);
# publish the port on the host's loopback, or put it behind the proxy (compose.yaml). The
# server finds the bundled models, the OpenAPI text and the web client in
# /usr/local/share/pdeface (beside its bin/). Admin routes stay closed unless
# PDEFACE_ADMIN_TOKEN is set.
ENTRYPOINT ["/usr/local/bin/pdeface-server"]
CMD ["--bind", "0.0.0.0", "--port", "8080"]
# No curl in the image: bash's /dev/tcp is enough for a readiness probe.
HEALTHCHECK --interval=10s --timeout=3s --start-period=20s --retries=3 \
  CMD ["/bin/bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/8080 && printf 'GET /readyz HTTP/1.0\\r\\n\\r\\n' >&3 && head -1 <&3 | grep -q ' 200 '"]
# SIGTERM drains in-flight requests and exits 0 (docker stop sends it).
STOPSIGNAL SIGTERM
