# semmap-server in a container. Build from the repository root:
#
#   docker build -f docker/Dockerfile -t semmap .
#   docker compose -f docker/compose.yaml up        (models from ./models)
#
# Stage "build": Debian 12 with the same install script the README runs,
# then a Release build of only the binaries the image ships.
# Stage "runtime": Debian 12 slim with only the shared libraries those
# binaries load (derived from the binaries by docker/runtime-packages.sh, so
# the list cannot drift from the build), the binaries, and nothing else.
FROM debian:12 AS build
ENV DEBIAN_FRONTEND=noninteractive
WORKDIR /src
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN scripts/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . .
RUN rm -rf build \
 && cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release \
 && cmake --build build --target semmap-server semmap -j"$(nproc)"
# Runtime package list and our own shared libraries (libsemmap_map.so).
RUN docker/runtime-packages.sh --copy-unowned /out/lib build/server/semmap-server build/client/semmap \
      > /out/runtime-packages.txt \
 && cat /out/runtime-packages.txt

FROM debian:12-slim AS runtime
ENV DEBIAN_FRONTEND=noninteractive
COPY --from=build /out/runtime-packages.txt /tmp/runtime-packages.txt
RUN apt-get update \
 && xargs -a /tmp/runtime-packages.txt apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt
COPY --from=build /out/lib/ /usr/local/lib/
RUN ldconfig
COPY --from=build /src/build/server/semmap-server /usr/local/bin/semmap-server
COPY --from=build /src/build/client/semmap /usr/local/bin/semmap
RUN useradd --system --no-create-home semmap \
 && mkdir -p /models /maps /data /secrets && chown semmap /models /maps /data
USER semmap
# Inside the container the server must listen on all interfaces for port
# publishing to work, and beyond loopback semmap-server insists on TLS and
# tokens (docs/security.md). The default command takes them from the
# /secrets volume: server.crt and server.key (subjectAltName localhost for
# the health check), tokens.txt ('token tenant [role]' lines) and ca.crt
# (the CA that signed server.crt, for the health check). To run without
# them, replace the command by `--insecure` and publish the ports on the
# host's loopback only (docs/operations.md "Docker").
EXPOSE 50051 9464
VOLUME ["/models", "/maps", "/data", "/secrets"]
# The standard gRPC health service: the one call that needs no token, so
# the check runs as an unprivileged caller. With TLS it verifies the server
# against /secrets/ca.crt.
HEALTHCHECK --interval=30s --timeout=10s CMD ["/bin/sh", "-c", \
  "if [ -f /secrets/ca.crt ]; then exec semmap health --server localhost:50051 --tls-ca /secrets/ca.crt; else exec semmap health --server 127.0.0.1:50051; fi"]
ENTRYPOINT ["semmap-server", "--listen", "0.0.0.0:50051", "--metrics-listen", "0.0.0.0:9464", \
            "--model-dir", "/models", "--map-dir", "/maps", "--data-dir", "/data"]
CMD ["--tls-cert", "/secrets/server.crt", "--tls-key", "/secrets/server.key", \
     "--auth-tokens", "/secrets/tokens.txt"]
