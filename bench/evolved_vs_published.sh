#!/usr/bin/env bash
# Is an evolved controller as good as the published one? Post-evaluates a controller and
# the published A+P (docs/model.md §5) in one scenario on the same fresh trials (two
# evaluation experiments with one seed: trial i starts the same for both), at 600 s and at
# 1500 s, and prints per duration mean F, success with its 95 % Wilson interval, trials
# completed, median completion time with its bootstrap interval, and the two-sided
# Mann-Whitney test of completion times (never completed = +infinity), from GET /compare.
#   bash bench/evolved_vs_published.sh CONTROLLER [TRIALS] [SEED] [SCENARIO]
# CONTROLLER: 8 comma-separated values, or a JSON results file of an evolution (herdlab run
# --out or herdlab evolve --out: its final controller). TRIALS defaults to 100, SEED to
# 4711, SCENARIO to combined (5 + 5; active: 10 + 0, passive: 0 + 10). Uses build/herdlab
# and python3; talks only to 127.0.0.1. About 1 min on 2 cores for 100 trials.
set -euo pipefail
cd "$(dirname "$0")/.."
controller="${1:?usage: bench/evolved_vs_published.sh CONTROLLER [TRIALS] [SEED] [SCENARIO]}"
trials="${2:-100}"
seed="${3:-4711}"
scenario="${4:-combined}"
bin="$PWD/build/herdlab"
work="$(mktemp -d)"
trap 'kill "${server:-}" 2>/dev/null || true; rm -rf "$work"' EXIT

if [ -f "$controller" ]; then
  values="$(python3 -c 'import json,sys; print(",".join(repr(v) for v in json.load(open(sys.argv[1]))["final_controller"]["values"]))' "$controller")"
else
  values="$controller"
fi
case "$scenario" in
  combined) na=5; np=5 ;;
  active) na=10; np=0 ;;
  passive) na=0; np=10 ;;
  *) echo "evolved_vs_published.sh: SCENARIO must be combined, active or passive" >&2; exit 2 ;;
esac

ids=()
for duration in 600 1500; do
  for who in evolved published; do
    if [ $who = evolved ]; then ref="[$values]"; else ref='"A+P"'; fi
    cat >"$work/$who-$duration.json" <<JSON
{"kind": "evaluation", "name": "$who, $duration s", "seed": $seed,
 "params": {"controller": $ref, "shepherds": 3, "active": $na, "passive": $np,
            "trials": $trials, "duration": $duration}}
JSON
    "$bin" run "$work/$who-$duration.json" --db "$work/check.db" --threads 2 >/dev/null 2>"$work/$who-$duration.log"
    ids+=("$(grep -o 'experiment [0-9]*' "$work/$who-$duration.log" | head -1 | cut -d' ' -f2)")
  done
done

"$bin" serve --db "$work/check.db" --port 0 >"$work/serve.log" 2>&1 &
server=$!
for _ in $(seq 100); do
  port="$(grep -o '127.0.0.1:[0-9]*' "$work/serve.log" | head -1 | cut -d: -f2 || true)"
  [ -n "$port" ] && break
  sleep 0.1
done
[ -n "$port" ] || { echo "evolved_vs_published.sh: the server did not start" >&2; cat "$work/serve.log" >&2; exit 1; }

echo "evolved controller: $values"
echo "scenario $scenario (m = 3, $na + $np), $trials trials per duration, seed $seed; a = evolved, b = published A+P"
echo
echo "| duration | controller | mean F | success [95 % CI] | completed | median completion [95 % CI] | Mann-Whitney p |"
echo "|---|---|---|---|---|---|---|"
for k in 0 1; do
  a=${ids[$((2 * k))]}
  b=${ids[$((2 * k + 1))]}
  duration=$([ $k = 0 ] && echo 600 || echo 1500)
  curl -sf "http://127.0.0.1:$port/compare?ids=$a,$b" >"$work/compare.json"
  for side in a b; do
    id=$([ $side = a ] && echo "$a" || echo "$b")
    curl -sf "http://127.0.0.1:$port/experiments/$id/results" >"$work/results-$side.json"
  done
  python3 - "$work" "$duration" <<'PY'
import json, sys
work, duration = sys.argv[1], sys.argv[2]
cell = json.load(open(f"{work}/compare.json"))["cells"][0]
fmt = lambda x, d=3: "never" if x is None else f"{x:.{d}f}"
for side, name in (("a", "evolved"), ("b", "A+P")):
    s = cell[side]
    f = json.load(open(f"{work}/results-{side}.json"))["cells"][0]["mean_fitness"]
    lo, hi = s["success_ci95"]
    mlo, mhi = s["completion_median_ci95"]
    p = f"{cell['mann_whitney_p']:.3g} (U = {cell['mann_whitney_u']:.0f}, {cell['mann_whitney_method']})" if side == "a" else ""
    print(f"| {duration} s | {name} | {f:.3e} | {s['mean_success']:.3f} [{lo:.3f}, {hi:.3f}] | {s['completed']}/{s['trials']} | "
          f"{fmt(s['completion_median'], 1)} [{fmt(mlo, 1)}, {fmt(mhi, 1)}] | {p} |")
PY
done
