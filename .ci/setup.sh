#!/usr/bin/env bash
# herdlab set-up: installs the Debian packages the project needs (only those missing),
# fetches the dashboard's plotting library with npm (pinned by web/package-lock.json),
# then configures and builds in ./build. Both README commands start with it.
#   bash .ci/setup.sh        what `herdlab serve` needs
#   bash .ci/setup.sh test   also what the tests need (Debian's chromium for the browser tests)
# HERDLAB_CMAKE_ARGS="-D..." adds CMake options (docker/Dockerfile uses it).
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  build-essential cmake pkg-config
  libbox2d-dev libeigen3-dev libboost-dev libsqlite3-dev nlohmann-json3-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev sqlite3
  libopenmpi-dev openmpi-bin zlib1g-dev
)
command -v npm >/dev/null || packages+=(nodejs npm)
[ "${1:-}" = "test" ] && packages+=(chromium curl)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# the dashboard: plotting library (and, for the tests, playwright-core) from the lockfile
if [ ! -f web/vendor/plotly.min.js.gz ] || [ web/package-lock.json -nt web/vendor/plotly.min.js.gz ]; then
  (cd web && npm ci --no-audit --no-fund --loglevel=error && node scripts/vendor.mjs >/dev/null)
fi

# HERDLAB_CMAKE_ARGS: more -D options (the container's build leaves out MPI and the tests)
# shellcheck disable=SC2086
cmake --preset release ${HERDLAB_CMAKE_ARGS:-} >/dev/null  # build/, Release (CMakePresets.json)
cmake --build build -j2
