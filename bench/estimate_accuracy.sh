#!/usr/bin/env bash
# How well `herdlab run --estimate` predicts the wall time of a run on this machine: the
# seven quick presets and two generalization sweeps (crowded worlds), each estimated and
# then run with 2 threads into a fresh database (the calibration is measured first, by
# herdlab calibrate, and every estimate uses it). Prints a Markdown table:
#   bash bench/estimate_accuracy.sh [OUT_DIR] [REPS]   (about 18 min on 2 idle cores)
# Each spec is run REPS times (default 3), each time into a copy of the calibrated
# database, and "actual" is the median wall time with the fastest and slowest run: here a
# run of under a minute varies by up to a fifth from one run to the next, the same trials.
# "error" is estimate / median actual - 1. "cpu error" compares instead the estimated CPU
# time (estimate x threads x the two-worker efficiency) with the median CPU time the runs
# took, which a busy machine distorts far less than wall time.
set -euo pipefail
cd "$(dirname "$0")/.."
herdlab="${HERDLAB_BIN:-$PWD/build/herdlab}"
[ -x "$herdlab" ] || { echo "estimate_accuracy.sh: build this tree first (cmake --build build)" >&2; exit 2; }
out="${1:-$(mktemp -d)}"
reps="${2:-3}"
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
            "trials": 10, "duration": 1500}}
JSON
specs=()
for name in evolution-A evolution-P evolution-AP generalization ratio speed noise; do specs+=("presets/quick/$name.json"); done
specs+=("$out/crowded.json" "$out/spread.json")

echo "| spec | trials | estimate | actual, median of $reps (min–max) | error | cpu error |"
echo "|---|---|---|---|---|---|"
eff=$(grep -o '"two_worker_efficiency": [0-9.]*' "$out/calibration.json" | awk '{print $2}')
# median of a column of numbers
median() { sort -g | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
for spec in "${specs[@]}"; do
  est=$("$herdlab" run "$spec" --estimate --threads 2 --db "$db")
  wall_est=$(echo "$est" | grep -o '"wall_seconds": [0-9.e+-]*' | awk '{print $2}')
  trials=$(echo "$est" | grep -o '"trials": [0-9]*' | awk '{print $2}')
  # wall and CPU seconds of each run, each into a fresh copy of the calibrated database
  : >"$out/times.txt"
  for ((r = 0; r < reps; r++)); do
    cp "$db" "$out/rep.db"
    /usr/bin/time -f "%e %U %S" -o "$out/time.txt" "$herdlab" run "$spec" --threads 2 --db "$out/rep.db" >/dev/null 2>"$out/run.log"
    cat "$out/time.txt" >>"$out/times.txt"
    rm -f "$out/rep.db"*
  done
  wall=$(awk '{print $1}' "$out/times.txt" | median)
  cpu=$(awk '{print $2 + $3}' "$out/times.txt" | median)
  lo=$(awk '{print $1}' "$out/times.txt" | sort -g | head -1)
  hi=$(awk '{print $1}' "$out/times.txt" | sort -g | tail -1)
  awk -v s="$(basename "$spec")" -v n="$trials" -v e="$wall_est" -v w="$wall" -v c="$cpu" -v lo="$lo" -v hi="$hi" -v f="$eff" 'BEGIN {
    printf "| `%s` | %d | %.1f s | %.1f s (%.1f–%.1f) | %+.0f %% | %+.0f %% |\n", s, n, e, w, lo, hi, 100 * (e / w - 1), 100 * (e * 2 * f / c - 1)
  }'
done
