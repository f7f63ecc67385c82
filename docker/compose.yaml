# semmap-server with a model volume. From the repository root:
#
#   mkdir -p models && cp my.forest models/
#   docker compose -f docker/compose.yaml up --build
#   build/client/semmap models --server 127.0.0.1:50051
#
# Models: every *.forest in ./models is loaded at start; `docker compose kill
# -s HUP semmap` (or `semmap models --reload`) rescans it. Saved maps land in
# the named volume semmap-maps; sessions are journaled into semmap-data and
# come back after a crash, an OOM kill or a redeploy. Ports are published on
# the host's loopback only: the service has no authentication.
services:
  semmap:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: semmap:latest
    command: ["--log-level", "info", "--max-sessions", "16"]
    ports:
      - "127.0.0.1:50051:50051"
      - "127.0.0.1:9464:9464"
    volumes:
      - ${SEMMAP_MODEL_DIR:-../models}:/models:ro
      - semmap-maps:/maps
      - semmap-data:/data
    stop_signal: SIGTERM
    stop_grace_period: 15s
    restart: unless-stopped

volumes:
  semmap-maps:
  semmap-data:
