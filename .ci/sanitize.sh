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
case "$kind" in thread|address) ;; *) echo "sanitize.sh: thread or address, not '$kind'" >&2; exit 2 ;; esac
# The cost model's tests calibrate in the quick mode (one round of shorter trials: the
# instrumented simulation is slower; jobs/estimate/cost_model.h); the server tests take the
# reference machine's speed as every test build does (tests/CMakeLists.txt). The presets'
# test is left out: its wall-time estimates time this build's own, slower, simulation.
# (CMakePresets.json: the folder build-$kind, the flags, the targets and the tests.)
export HERDLAB_CALIBRATION=quick
cmake --preset "$kind" >/dev/null
cmake --build --preset "$kind"
ctest --preset "$kind"
