# herdlab in a container: `docker compose -f docker/compose.yaml up` (see docs/install.md).
# Build stage: the README's own set-up script (Debian packages, CMake build), without
# what the service does not use: MPI (a cluster's herdlab, not a server's), tests, benchmarks.
FROM debian:bookworm AS build
WORKDIR /src
COPY . .
RUN HERDLAB_CMAKE_ARGS="-DHERDLAB_MPI=OFF -DHERDLAB_BUILD_TESTS=OFF -DHERDLAB_BENCHMARKS=OFF" bash .ci/setup.sh \
 && cmake --install build --prefix /install

# Runtime stage: the binary, the dashboard's files and the shared libraries it links
# (Box2D, SQLite) and zlib; curl for the HEALTHCHECK.
FROM debian:bookworm-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends libbox2d2 libsqlite3-0 zlib1g curl \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --home-dir /var/lib/herdlab --create-home herdlab \
 && mkdir -p /var/lib/herdlab/data && chown herdlab:herdlab /var/lib/herdlab/data
# what `cmake --install` lays out: bin/herdlab, share/herdlab/ (the dashboard as served,
# the presets, the Slurm job), share/doc/herdlab/
COPY --from=build /install/ /usr/local/
USER herdlab
WORKDIR /var/lib/herdlab
# the database lives on a volume
VOLUME ["/var/lib/herdlab/data"]
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=3s --start-period=10s CMD curl -fsS http://127.0.0.1:8080/health || exit 1
# beyond loopback herdlab serve insists on a token: pass HERDLAB_TOKEN
ENTRYPOINT ["herdlab", "serve", "--host", "0.0.0.0", "--port", "8080", "--db", "/var/lib/herdlab/data/herdlab.db", "--web", "/usr/local/share/herdlab/web"]
