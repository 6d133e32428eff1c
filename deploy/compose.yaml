# Detour x 3 replicas, a Zenoh router and an HTTP load balancer, for Docker Compose (>= 2.23) or
# podman-compose. See docs/deploy.md.
#
#   scripts/container-smoke --keep-wheelhouse   # or make ./wheelhouse as docs/deploy.md shows
#   docker compose -f deploy/compose.yaml up --build --scale detour=3
#
# HTTP: every replica answers POST /v1/plan; nginx spreads requests over them (any load balancer
# will do: replicas share nothing). Zenoh: every replica is a peer connected to the router; robots
# connect to the router too, and the replicas share the queries as issue 5 describes (per-replica
# keys plus the live set from liveliness tokens detour/replicas/<id>).
#
# Only explicit Zenoh endpoints: multicast scouting and gossip are off in the router (zenohd.json5)
# and in Detour (its default). Both published ports bind the host's loopback only; publish them on a
# real address (e.g. "192.0.2.10:8000:8000") to serve other hosts.
name: detour

services:
  zenoh-router:
    image: eclipse/zenoh:1.10.2 # match the eclipse-zenoh version in the Detour image
    command: ["--config", "/etc/zenoh/zenohd.json5"]
    configs:
      - source: zenohd
        target: /etc/zenoh/zenohd.json5
    ports:
      - "127.0.0.1:7447:7447" # robots and tools on this host: connect to tcp/127.0.0.1:7447
    init: true
    user: "65532:65532" # zenohd needs no privilege: an unprivileged port, no writes
    read_only: true
    tmpfs: [/tmp]
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    restart: unless-stopped

  detour:
    build:
      context: ..
      dockerfile: Dockerfile
    image: localhost/detour:0.1.0 # the project's version (pyproject.toml): a pinned tag, never :latest
    deploy:
      replicas: 3
      resources:
        limits: { cpus: "1.0", memory: 512M }
    environment:
      DETOUR_HOST: 0.0.0.0
      DETOUR_PORT: "8000"
      # One process per container (its CPU limit is one core): scale out with replicas.
      DETOUR_WORKERS: "1"
      DETOUR_LOG_LEVEL: info
      DETOUR_ZENOH__ENABLED: "true"
      DETOUR_ZENOH__MODE: peer
      DETOUR_ZENOH__LISTEN: tcp/0.0.0.0:7447
      DETOUR_ZENOH__CONNECT: tcp/zenoh-router:7447
      DETOUR_ZENOH__PREFIX: detour
      # DETOUR_API_TOKEN: set it (from a secret) to require 'Authorization: Bearer ...' on /v1
    expose: ["8000", "7447"]
    depends_on: [zenoh-router]
    # The image's HEALTHCHECK asks /healthz; SIGTERM drains HTTP and closes the Zenoh session.
    stop_signal: SIGTERM
    stop_grace_period: 10s
    read_only: true
    tmpfs: [/tmp]
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    restart: unless-stopped

  http:
    image: nginx:1.27-alpine
    configs:
      - source: nginx
        target: /etc/nginx/nginx.conf
    ports:
      - "127.0.0.1:8000:8000" # POST http://127.0.0.1:8000/v1/plan
    depends_on:
      detour:
        condition: service_healthy
    restart: unless-stopped

configs:
  zenohd:
    file: ./zenohd.json5
  nginx:
    # nginx resolves "detour" once at start to every replica's address and balances round-robin;
    # restart it after scaling (or use a load balancer that re-resolves).
    content: |
      events {}
      http {
        upstream detour {
          server detour:8000;
          keepalive 32;
        }
        server {
          listen 8000;
          client_max_body_size 2m;
          location / {
            proxy_pass http://detour;
            proxy_http_version 1.1;
            proxy_set_header Connection "";
            proxy_next_upstream error timeout;
          }
        }
      }
