#!/usr/bin/env bash
# The Dockerfile's two stages replayed without a Docker engine (none runs on the machines
# herdlab is developed on): debootstrap makes a bare Debian bookworm in a folder, the build
# stage's one command runs in it, then a minimal bookworm gets the runtime stage's packages,
# files and user, and its ENTRYPOINT must answer /health (the HEALTHCHECK) and refuse a
# change without the token. Needs root, debootstrap and the network to Debian and npm.
#   sudo bash docker/check-without-docker.sh [WORK_DIR]     (default /tmp/herdlab-docker-check)
set -euo pipefail
cd "$(dirname "$0")/.."
work="${1:-/tmp/herdlab-docker-check}"
mirror=http://deb.debian.org/debian
command -v debootstrap >/dev/null || apt-get install -y -qq debootstrap >/dev/null
mkdir -p "$work"

in_root() {  # in_root ROOT COMMAND...: runs COMMAND in the chroot, with /proc, /dev, DNS
  local root="$1"; shift   # and the certificates this machine trusts (a TLS proxy's, say)
  cp /etc/resolv.conf "$root/etc/resolv.conf"
  cp /etc/ssl/certs/ca-certificates.crt "$root/etc/host-ca-certificates.crt"
  mountpoint -q "$root/proc" || mount -t proc proc "$root/proc"
  mountpoint -q "$root/dev" || mount --bind /dev "$root/dev"
  chroot "$root" "$@"
}
cleanup() {
  for root in "$work/build" "$work/runtime"; do
    umount "$root/dev" "$root/proc" 2>/dev/null || true
  done
}
trap cleanup EXIT

# FROM debian:bookworm AS build; COPY . .; RUN bash .ci/setup.sh && cmake --install build --prefix /install
build="$work/build"
[ -x "$build/bin/bash" ] || debootstrap --variant=minbase bookworm "$build" "$mirror" >/dev/null
rm -rf "$build/src"
git ls-files -z | rsync -a --from0 --files-from=- ./ "$build/src/"
grep -q 'bash .ci/setup.sh \\$' docker/Dockerfile || { echo "the Dockerfile's build stage no longer runs .ci/setup.sh"; exit 1; }
grep -q 'cmake --install build --prefix /install$' docker/Dockerfile || { echo "the Dockerfile's build stage no longer installs into /install"; exit 1; }
# the RUN line's own environment (e.g. HERDLAB_CMAKE_ARGS="...")
run_env=$(sed -n 's/^RUN \(.*\) bash \.ci\/setup\.sh \\$/\1/p' docker/Dockerfile)
time in_root "$build" env NODE_EXTRA_CA_CERTS=/etc/host-ca-certificates.crt bash -c "cd /src && $run_env bash .ci/setup.sh && rm -rf /install && cmake --install build --prefix /install" \
  >"$work/build.log" 2>&1 || { tail -30 "$work/build.log"; exit 1; }
echo "build stage: ok ($work/build.log)"

# FROM debian:bookworm-slim; RUN apt-get install ...; useradd; COPY --from=build ...
runtime="$work/runtime"
[ -x "$runtime/bin/bash" ] || debootstrap --variant=minbase bookworm "$runtime" "$mirror" >/dev/null
packages=$(sed -n 's/.*apt-get install -y --no-install-recommends \(.*\) \\$/\1/p' docker/Dockerfile)
in_root "$runtime" bash -c "apt-get update -qq && apt-get install -y -qq --no-install-recommends $packages >/dev/null"
in_root "$runtime" bash -c 'id herdlab >/dev/null 2>&1 || useradd --system --home-dir /var/lib/herdlab --create-home herdlab;
  mkdir -p /var/lib/herdlab/data && chown herdlab:herdlab /var/lib/herdlab/data'
# COPY --from=build /install/ /usr/local/
rm -rf "$runtime/usr/local/bin/herdlab" "$runtime/usr/local/share/herdlab" "$runtime/usr/local/share/doc/herdlab"
cp -a "$build/install/." "$runtime/usr/local/"

# ENTRYPOINT as the herdlab user, with the token; then the HEALTHCHECK's command
entry=$(sed -n 's/^ENTRYPOINT \[\(.*\)\]$/\1/p' docker/Dockerfile | tr -d '",')
port=18080
in_root "$runtime" su -s /bin/sh herdlab -c "cd /var/lib/herdlab && HERDLAB_TOKEN=check-token-0123456789 exec ${entry/8080/$port}" \
  >"$work/serve.log" 2>&1 &
trap 'pkill -f "herdlab serve --host 0.0.0.0 --port $port" || true; cleanup' EXIT
for _ in $(seq 100); do curl -fsS "http://127.0.0.1:$port/health" >/dev/null 2>&1 && break; sleep 0.1; done
curl -fsS "http://127.0.0.1:$port/health"; echo
code=$(curl -s -o /dev/null -w '%{http_code}' -X POST "http://127.0.0.1:$port/experiments" -d '{"kind":"evaluation"}')
[ "$code" = 401 ] || { echo "a change without the token got $code, not 401"; exit 1; }
curl -fsS -o /dev/null "http://127.0.0.1:$port/" && echo "runtime stage: ok (dashboard served, /health answers, changes need the token)"
