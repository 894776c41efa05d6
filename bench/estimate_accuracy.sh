#!/usr/bin/env bash
# How well `herdlab run --estimate` predicts the wall time of a run on this machine: the
# seven quick presets and two generalization sweeps (crowded worlds), each estimated and
# then run with 2 threads (the calibration is measured first, by herdlab calibrate, and
# every estimate uses it). Prints a Markdown table:
#   bash bench/estimate_accuracy.sh [OUT_DIR] [REPS]   (about 20 min on 2 idle cores)
#   HERDLAB_LOAD=1 bash bench/estimate_accuracy.sh ...  the same on a loaded machine: once
#   calibrated, another process (`herdlab simulate` on 2 threads) runs beside every run
#   and probe, as other work on a shared machine would
# Each spec is run REPS times (default 3): the first into the database that keeps every
# spec's first run (below: "corrected"), the others each into a fresh copy of the
# calibrated database. "actual" is the median wall time with the fastest and slowest run: here a
# run of under a minute varies by up to a fifth from one run to the next, the same trials.
# "error" is estimate / median actual - 1. "cpu error" compares instead the estimated CPU
# time (estimate x threads x the two-worker efficiency) with the median CPU time the runs
# took, which a busy machine distorts far less than wall time. "machine" is this machine's
# speed while the spec ran against its speed when calibrated: before each run and after the
# last, `herdlab calibrate` measures again (into a scratch database), and the column gives
# the mean of those factors over the first calibration's (all three sizes averaged); above 1
# the machine was slower than at the calibration. "adjusted" is the error with the estimate
# scaled by that ratio: what is left of the error once the machine's drift is taken out.
# "corrected" is the estimate as a researcher's own database gives it after the specs above
# it in the table: each spec's first run goes into one database that keeps them all (the
# others into copies of the calibrated one), so its finished sweeps correct the estimates
# of the specs after it (the cost model's correction, jobs/estimate/cost_model.h); "(k)" is
# how many finished experiments the correction is the median of. The sweeps come first, the
# evolutions (which correct nothing themselves) last.
set -euo pipefail
# OUT_DIR and HERDLAB_BIN as the caller named them, before the cd
out="$(realpath -m "${1:-$(mktemp -d)}")"
[ -z "${HERDLAB_BIN:-}" ] || HERDLAB_BIN="$(realpath -m "$HERDLAB_BIN")"
cd "$(dirname "$0")/.."
herdlab="${HERDLAB_BIN:-$PWD/build/herdlab}"
[ -x "$herdlab" ] || { echo "estimate_accuracy.sh: build this tree first (cmake --build build)" >&2; exit 2; }
reps="${2:-3}"
mkdir -p "$out"
db="$out/estimate.db"
kept="$out/kept.db"  # the researcher's database: every spec's first run
rm -f "$db"* "$kept"*
"$herdlab" calibrate --db "$db" >"$out/calibration.json" 2>/dev/null
cp "$db" "$kept"
if [ "${HERDLAB_LOAD:-0}" = 1 ]; then
  "$herdlab" simulate --trials 100000 --threads 2 --duration 1500 >/dev/null 2>&1 &  # about an hour of CPU
  load=$!
  trap 'kill "$load" 2>/dev/null || true' EXIT
  sleep 1
  kill -0 "$load" 2>/dev/null || { echo "estimate_accuracy.sh: the load (herdlab simulate) did not start" >&2; exit 1; }
  echo "(loaded: herdlab simulate on 2 threads, pid $load, beside every run)"
fi
# the mean of a calibration's factors (its JSON on stdin)
factors_mean() { python3 -c 'import json, sys; f = json.load(sys.stdin)["factors"]; print(sum(f) / len(f))'; }
calibrated=$(factors_mean <"$out/calibration.json")
probe() { rm -f "$out/probe.db"*; "$herdlab" calibrate --db "$out/probe.db" 2>/dev/null | factors_mean >>"$out/probes.txt"; }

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
for name in ratio speed noise; do specs+=("presets/quick/$name.json"); done
specs+=("$out/crowded.json" "$out/spread.json")
for name in generalization evolution-A evolution-P evolution-AP; do specs+=("presets/quick/$name.json"); done

echo "| spec | trials | estimate | actual, median of $reps (min–max) | error | cpu error | machine | adjusted | corrected (k) | its error |"
echo "|---|---|---|---|---|---|---|---|---|---|"
eff=$(grep -o '"two_worker_efficiency": [0-9.]*' "$out/calibration.json" | awk '{print $2}')
# median of a column of numbers
median() { sort -g | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
for spec in "${specs[@]}"; do
  est=$("$herdlab" run "$spec" --estimate --threads 2 --db "$db")
  wall_est=$(echo "$est" | grep -o '"wall_seconds": [0-9.e+-]*' | awk '{print $2}')
  trials=$(echo "$est" | grep -o '"trials": [0-9]*' | awk '{print $2}')
  kept_est=$("$herdlab" run "$spec" --estimate --threads 2 --db "$kept")
  wall_kept=$(echo "$kept_est" | grep -o '"wall_seconds": [0-9.e+-]*' | awk '{print $2}')
  kept_from=$(echo "$kept_est" | grep -o '"correction_from": [0-9]*' | awk '{print $2}')
  # wall and CPU seconds of each run: the first into the kept database, the others each
  # into a fresh copy of the calibrated one
  : >"$out/times.txt"
  : >"$out/probes.txt"
  for ((r = 0; r < reps; r++)); do
    probe
    if ((r == 0)); then into="$kept"; else into="$out/rep.db"; cp "$db" "$into"; fi
    /usr/bin/time -f "%e %U %S" -o "$out/time.txt" "$herdlab" run "$spec" --threads 2 --db "$into" >/dev/null 2>"$out/run.log"
    cat "$out/time.txt" >>"$out/times.txt"
    rm -f "$out/rep.db"*
  done
  probe
  machine=$(awk -v c="$calibrated" '{s += $1} END {print s / NR / c}' "$out/probes.txt")
  wall=$(awk '{print $1}' "$out/times.txt" | median)
  cpu=$(awk '{print $2 + $3}' "$out/times.txt" | median)
  lo=$(awk '{print $1}' "$out/times.txt" | sort -g | head -1)
  hi=$(awk '{print $1}' "$out/times.txt" | sort -g | tail -1)
  awk -v s="$(basename "$spec")" -v n="$trials" -v e="$wall_est" -v w="$wall" -v c="$cpu" -v lo="$lo" -v hi="$hi" -v f="$eff" -v m="$machine" \
      -v k="$wall_kept" -v kf="$kept_from" 'BEGIN {
    printf "| `%s` | %d | %.1f s | %.1f s (%.1f–%.1f) | %+.0f %% | %+.0f %% | %.2f | %+.0f %% | %.1f s (%d) | %+.0f %% |\n", s, n, e, w, lo, hi, 100 * (e / w - 1), 100 * (e * 2 * f / c - 1), m, 100 * (e * m / w - 1), k, kf, 100 * (k / w - 1)
  }'
done
rm -f "$out/probe.db"* "$out/probes.txt" "$out/time.txt" "$out/times.txt"
