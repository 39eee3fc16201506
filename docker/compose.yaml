# Three pdeface-server replicas behind nginx.  From the repository root:
#   docker compose -f docker/compose.yaml up --build
#   curl -s http://127.0.0.1:8080/healthz
# (scripts/replicas.sh shows the same topology with plain processes, where no engine runs.)
name: pdeface
services:
  pdeface:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: pdeface:latest
    deploy:
      replicas: 3
      resources:
        limits: {cpus: "1.0", memory: 1g}
    environment:
      # Unset: admin routes stay closed. Set it (from a secret) to enable POST /admin/reload.
      PDEFACE_ADMIN_TOKEN: ${PDEFACE_ADMIN_TOKEN:-}
    # Not published: only nginx reaches the replicas.
    expose: ["8080"]
    read_only: true
    tmpfs: [/tmp]
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    stop_signal: SIGTERM
    stop_grace_period: 15s
    restart: unless-stopped
    healthcheck:
      test: ["CMD", "/bin/bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/8080 && printf 'GET /readyz HTTP/1.0\\r\\n\\r\\n' >&3 && head -1 <&3 | grep -q ' 200 '"]
      interval: 10s
      timeout: 3s
      retries: 3
      start_period: 20s

  nginx:
    build:
      context: ..
      dockerfile: docker/nginx.Dockerfile
    image: pdeface-nginx:latest
    depends_on:
      pdeface: {condition: service_healthy}
    ports: ["127.0.0.1:8080:80"]
    read_only: true
    tmpfs: [/tmp, /run, /var/log/nginx]
    restart: unless-stopped
