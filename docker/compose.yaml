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
#
# A cluster (profile "cluster"; docs/operations.md "Replicas behind a
# proxy"): etcd, three replicas sharing the volume semmap-cluster-data, and
# HAProxy (docker/haproxy.cfg) as the one address, published on
# 127.0.0.1:50050. Put proxy.pem (certificate and key of the proxy) beside
# the other secrets; the replicas' certificate must name semmap-r1..3.
#
#   docker compose -f docker/compose.yaml --profile cluster up --build
#
# docker/k8s/ holds the same topology for Kubernetes; deploy_files_test
# (tests/deploy) checks that the two agree.
x-replica: &replica
  image: semmap:latest
  profiles: ["cluster"]
  depends_on: [etcd]
  volumes:
    - ${SEMMAP_MODEL_DIR:-../models}:/models:ro
    - semmap-cluster-data:/data
    - ${SEMMAP_SECRETS_DIR:-../secrets}:/secrets:ro
  stop_signal: SIGTERM
  stop_grace_period: 15s
  restart: unless-stopped

services:
  etcd:
    image: quay.io/coreos/etcd:v3.4.23
    profiles: ["cluster"]
    command: ["etcd", "--name", "semmap", "--data-dir", "/etcd-data",
              "--listen-client-urls", "http://0.0.0.0:2379",
              "--advertise-client-urls", "http://etcd:2379"]
    volumes:
      - semmap-etcd:/etcd-data
    restart: unless-stopped

  semmap-r1:
    <<: *replica
    command: ["--tls-cert", "/secrets/server.crt", "--tls-key", "/secrets/server.key",
              "--auth-tokens", "/secrets/tokens.txt", "--log-level", "info", "--max-sessions", "16",
              "--etcd", "http://etcd:2379", "--advertise", "semmap-r1:50051",
              "--lease-ttl-s", "10", "--drain-delay-s", "1"]
  semmap-r2:
    <<: *replica
    command: ["--tls-cert", "/secrets/server.crt", "--tls-key", "/secrets/server.key",
              "--auth-tokens", "/secrets/tokens.txt", "--log-level", "info", "--max-sessions", "16",
              "--etcd", "http://etcd:2379", "--advertise", "semmap-r2:50051",
              "--lease-ttl-s", "10", "--drain-delay-s", "1"]
  semmap-r3:
    <<: *replica
    command: ["--tls-cert", "/secrets/server.crt", "--tls-key", "/secrets/server.key",
              "--auth-tokens", "/secrets/tokens.txt", "--log-level", "info", "--max-sessions", "16",
              "--etcd", "http://etcd:2379", "--advertise", "semmap-r3:50051",
              "--lease-ttl-s", "10", "--drain-delay-s", "1"]

  proxy:
    image: haproxy:2.6
    profiles: ["cluster"]
    depends_on: [semmap-r1, semmap-r2, semmap-r3]
    ports:
      - "127.0.0.1:50050:50051"
    volumes:
      - ./haproxy.cfg:/usr/local/etc/haproxy/haproxy.cfg:ro
      - ${SEMMAP_SECRETS_DIR:-../secrets}:/secrets:ro
    restart: unless-stopped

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
  semmap-cluster-data:
  semmap-etcd:
