#!/usr/bin/env bash
# How well `herdlab run --estimate` predicts the wall time of a run on this machine: the
# seven quick presets and two generalization sweeps (crowded worlds), each estimated and
# then run with 2 threads into a fresh database (the calibration is measured first, by
# herdlab calibrate, and every estimate uses it). Prints a Markdown table:
#   bash bench/estimate_accuracy.sh [OUT_DIR]        (about 12 min on 2 idle cores)
# "error" is estimate / actual - 1. "cpu error" compares instead the estimated CPU time
# (estimate x threads x the two-worker efficiency) with the CPU time the run took, which a
# busy machine distorts far less than wall time.
set -euo pipefail
cd "$(dirname "$0")/.."
herdlab="${HERDLAB_BIN:-$PWD/build/herdlab}"
[ -x "$herdlab" ] || { echo "estimate_accuracy.sh: build this tree first (cmake --build build)" >&2; exit 2; }
out="${1:-$(mktemp -d)}"
mkdir -p "$out"
db="$out/estimate.db"
rm -f "$db"*
"$herdlab" calibrate --db "$db" >"$out/calibration.json" 2>/dev/null

cat >"$out/crowded.json" <<'JSON'
{"kind": "generalization", "name": "crowded sweep", "seed": 3,
 "params": {"controllers": ["A+P"], "scenarios": ["combined"], "shepherds": [5, 15], "elements": [20, 50, 80],
            "trials": 2, "duration": 1500}}
JSON
cat >"$out/spread.json" <<'JSON'
{"kind": "generalization", "name": "P, passive and combined, m 5", "seed": 3,
 "params": {"controllers": ["P"], "scenarios": ["passive", "combined"], "shepherds": [5], "elements": [20, 80],
            "trials": 4, "duration": 1500}}
JSON
specs=()
for name in evolution-A evolution-P evolution-AP generalization ratio speed noise; do specs+=("presets/quick/$name.json"); done
specs+=("$out/crowded.json" "$out/spread.json")

echo "| spec | trials | estimate | actual (2 threads) | error | cpu error |"
echo "|---|---|---|---|---|---|"
eff=$(grep -o '"two_worker_efficiency": [0-9.]*' "$out/calibration.json" | awk '{print $2}')
for spec in "${specs[@]}"; do
  est=$("$herdlab" run "$spec" --estimate --threads 2 --db "$db")
  wall_est=$(echo "$est" | grep -o '"wall_seconds": [0-9.e+-]*' | awk '{print $2}')
  trials=$(echo "$est" | grep -o '"trials": [0-9]*' | awk '{print $2}')
  # wall and CPU seconds of the run
  /usr/bin/time -f "%e %U %S" -o "$out/time.txt" "$herdlab" run "$spec" --threads 2 --db "$db" >/dev/null 2>"$out/run.log"
  read -r wall user sys <"$out/time.txt"
  awk -v s="$(basename "$spec")" -v n="$trials" -v e="$wall_est" -v w="$wall" -v c="$user" -v k="$sys" -v f="$eff" 'BEGIN {
    printf "| `%s` | %d | %.1f s | %.1f s | %+.0f %% | %+.0f %% |\n", s, n, e, w, 100 * (e / w - 1), 100 * (e * 2 * f / (c + k) - 1)
  }'
done
