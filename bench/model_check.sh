#!/usr/bin/env bash
# Does this tree simulate the same model as another revision? Not bit for bit (a change of
# Box2D's length unit changes rounding), but in distribution: for each of the nine cells
# {A, P, A+P} x {10 active, 5 + 5, 10 passive} at m = 3 and two crowded ones (m = 5 and
# m = 15, 25 + 25), 200 trials x 1500 s in both builds, the same world and seeds.
#   bash bench/model_check.sh [REV] [TRIALS]
# REV defaults to 427f21a (the commit before the speed-up), TRIALS to 200. It builds REV
# as bench/compare.sh does (../herdlab-compare-REV) and uses this tree's build/herdlab.
# A cell passes when the new mean success lies within the 95 % interval of the old one
# (mean +- 1.96 sd / sqrt(trials), widened to the Wilson interval of all the trials'
# elements where that is wider, e.g. when every trial succeeded) and the new median
# completion time within 5 % of the old one. Prints a Markdown table; exits 1 if a cell fails. About 15 min on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
rev="${1:-427f21a}"
trials="${2:-200}"
me=model_check.sh
# shellcheck source=bench/old_build.sh
source bench/old_build.sh  # (the working directory is the tree's root)

work="${MODEL_CHECK_DIR:-$(mktemp -d)}"
mkdir -p "$work"
# the same world written out for both builds (the random walk's default changed at 427f21a)
world='{"active": {"wheel_noise_std": 12.8}}'
cat >"$work/small.json" <<JSON
{"kind": "generalization", "name": "model check, m = 3", "seed": 2027, "world": $world,
 "params": {"controllers": ["A", "P", "A+P"], "scenarios": ["active", "combined", "passive"],
            "shepherds": [3], "elements": [10], "trials": $trials, "duration": 1500}}
JSON
cat >"$work/crowded.json" <<JSON
{"kind": "generalization", "name": "model check, crowded", "seed": 2027, "world": $world,
 "params": {"controllers": ["A+P"], "scenarios": ["combined"], "shepherds": [5, 15],
            "elements": [50], "trials": $trials, "duration": 1500}}
JSON
for build in old new; do
  bin=$old; [ $build = new ] && bin=$new
  for spec in small crowded; do
    [ -f "$work/$build-$spec/cells.csv" ] && continue
    echo "model_check: $build build, $spec cells" >&2
    "$bin" run "$work/$spec.json" --db "$work/$build.db" --csv "$work/$build-$spec" >/dev/null 2>"$work/$build-$spec.log"
  done
done

echo "herdlab $sha (old) against this tree (new): $trials trials x 1500 s per cell, the same seeds"
echo
echo "| controller | scenario | m | n_a + n_p | old success (95 % interval) | new success | old median completion | new | difference | pass |"
echo "|---|---|---|---|---|---|---|---|---|---|"
status=0
for spec in small crowded; do
  # cells.csv: experiment_id,kind,cell,controller,scenario,m,n_a,n_p,trials,mean_success,std_success,
  #            completed,completion_q1,completion_median,completion_q3,mean_fitness
  paste -d, "$work/old-$spec/cells.csv" "$work/new-$spec/cells.csv" | tail -n +2 | awk -F, '
    {
      n = $9; mo = $10; so = $11; mn = $26; co = $14; cn = $30; e = n * ($7 + $8)
      # the 95 % interval of the old mean success: from the trials (mean +- 1.96 sd / sqrt(n)),
      # and never narrower than the Wilson interval of its n x elements (which does not
      # collapse to a point when every trial succeeded)
      half = 1.96 * so / sqrt(n); z = 1.96
      centre = (mo + z * z / (2 * e)) / (1 + z * z / e)
      w = z * sqrt(mo * (1 - mo) / e + z * z / (4 * e * e)) / (1 + z * z / e)
      lo = mo - half; hi = mo + half
      if (centre - w < lo) lo = centre - w
      if (centre + w > hi) hi = centre + w
      ok_s = (mn >= lo && mn <= hi)
      if (co == "" || cn == "") { ok_c = (co == cn); diff = "" } else { d = (cn - co) / co; ok_c = (d <= 0.05 && d >= -0.05); diff = sprintf("%+.1f %%", 100 * d) }
      pass = (ok_s && ok_c) ? "yes" : "**no**"
      if (!(ok_s && ok_c)) bad = 1
      printf "| %s | %s | %s | %s + %s | %.3f (%.3f to %.3f) | %.3f | %s | %s | %s | %s |\n", $4, $5, $6, $7, $8, mo, lo, hi, mn, (co == "" ? "never" : sprintf("%.1f s", co)), (cn == "" ? "never" : sprintf("%.1f s", cn)), diff, pass
    }
    END { exit bad }' || status=1
done
exit $status
