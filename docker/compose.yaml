# semmap-server with a model volume. From the repository root:
#
#   mkdir -p models && cp my.forest models/
#   mkdir -p secrets   # server.crt, server.key, ca.crt, tokens.txt (docs/security.md)
#   docker compose -f docker/compose.yaml up --build
#   build/client/semmap models --server localhost:50051 --tls-ca secrets/ca.crt \
#     --token-file my-token.txt
#
# Models: every *.forest in ./models is loaded at start; `docker compose kill
# -s HUP semmap` (or `semmap models --reload`) rescans it. Saved maps land in
# the named volume semmap-maps; sessions are journaled into semmap-data and
# come back after a crash, an OOM kill or a redeploy.
#
# Security (docs/security.md): the server runs with TLS and tokens from
# ./secrets (SIGHUP also re-reads tokens.txt; renewed certificates are
# picked up within 10 s). Ports are published on the host's loopback only;
# to publish them beyond it, change the two "127.0.0.1:" prefixes. Without
# certificates and tokens, use command: ["--insecure", ...] instead, and
# keep the loopback prefixes: then anyone on this machine may use every
# session.
services:
  semmap:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: semmap:latest
    command: ["--tls-cert", "/secrets/server.crt", "--tls-key", "/secrets/server.key",
              "--auth-tokens", "/secrets/tokens.txt", "--log-level", "info", "--max-sessions", "16"]
    ports:
      - "127.0.0.1:50051:50051"
      - "127.0.0.1:9464:9464"
    volumes:
      - ${SEMMAP_MODEL_DIR:-../models}:/models:ro
      - semmap-maps:/maps
      - semmap-data:/data
      - ${SEMMAP_SECRETS_DIR:-../secrets}:/secrets:ro
    stop_signal: SIGTERM
    stop_grace_period: 15s
    restart: unless-stopped

volumes:
  semmap-maps:
  semmap-data:
