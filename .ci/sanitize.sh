#!/usr/bin/env bash
# The storage, pool, cost model and server tests under a sanitizer, in a build folder of its own:
#   bash .ci/sanitize.sh thread    ThreadSanitizer (tests/sanitizers/tsan.supp: Box2D's counters)
#   bash .ci/sanitize.sh address   AddressSanitizer and UndefinedBehaviorSanitizer
# The first finding stops the test, or the `herdlab serve` it runs, with an error. Built at
# -O1 with line tables (no NDEBUG: assertions stay on), only what these tests need, and
# as unity builds (up to 8 sources per compiler run, so that the JSON and HTTP headers are
# compiled far fewer times; sources of one target therefore keep distinct names even in
# their anonymous namespaces), which keeps both builds within minutes on two cores.
set -euo pipefail
cd "$(dirname "$0")/.."
kind="${1:?thread or address}"
dir="build-$kind"
cmake -S . -B "$dir" -DHERDLAB_SANITIZE="$kind" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O1 -g1" -DCMAKE_UNITY_BUILD=ON \
      -DHERDLAB_MPI=OFF -DHERDLAB_BENCHMARKS=OFF >/dev/null
cmake --build "$dir" -j2 --target herdlab jobs_tests server_tests
# The cost model's tests calibrate in the quick mode (one round of shorter trials: the
# instrumented simulation is slower; jobs/estimate/cost_model.h); the server tests take the
# reference machine's speed as every test build does (tests/CMakeLists.txt).
export HERDLAB_CALIBRATION=quick
# (not the presets' test: their wall-time estimates time this build's own, slower, simulation)
ctest --test-dir "$dir" --output-on-failure -j2 -R '^(Storage|Pool|CostModel|Server|Security|Http|Trials|Recovery|Serve)\.' \
      -E '^Server\.PresetsOfThePublishedStudy$'
