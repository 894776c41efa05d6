#!/usr/bin/env bash
# How well `herdlab calibrate` follows this machine's speed: each round calibrates with each
# given executable (default: this tree's build) and then times two fixed workloads on two
# threads, 24 trials of m 3, 5 + 5 and 6 trials of m 10, 25 + 25 (1500 s each). A calibration
# that measures the machine's speed gives a steady ratio of each workload's CPU time to its
# factor for that size (13 and 60 bodies); the ratio's coefficient of variation over the
# rounds is what the factor misses, the machine's own drift between the two included.
#   bash bench/calibration_stability.sh [ROUNDS] [HERDLAB ...]   (about 20 s a round)
set -euo pipefail
cd "$(dirname "$0")/.."
rounds="${1:-8}"
shift || true
bins=("$@")
[ ${#bins[@]} -gt 0 ] || bins=("$PWD/build/herdlab")
for b in "${bins[@]}"; do
  [ -x "$b" ] || { echo "calibration_stability.sh: no executable $b (cmake --build build)" >&2; exit 2; }
done
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
sim=("${bins[0]}" simulate --controller A+P --duration 1500 --threads 2 --seed 20261216)
# CPU seconds (user + system) of one command
cpu() { /usr/bin/time -f "%U %S" -o "$work/time" "$@" >/dev/null 2>&1; awk '{print $1 + $2}' "$work/time"; }
: >"$work/rows"
for ((r = 0; r < rounds; r++)); do
  row=""
  for i in "${!bins[@]}"; do
    # the factors for 13 and 60 bodies (the calibration's first two sizes)
    f=$("${bins[$i]}" calibrate --db "$work/$i.db" 2>/dev/null |
        python3 -c 'import json, sys; f = json.load(sys.stdin)["factors"]; print(f[0], f[1])')
    row="$row $f"
  done
  a=$(cpu "${sim[@]}" --shepherds 3 --active 5 --passive 5 --trials 24)
  b=$(cpu "${sim[@]}" --shepherds 10 --active 25 --passive 25 --trials 6)
  echo "round $((r + 1)):$row | 3+5+5: $a s, 10+25+25: $b s" >&2
  echo "$row $a $b" >>"$work/rows"
done
python3 - "$work/rows" "${bins[@]}" <<'PY'
import statistics, sys
rows = [list(map(float, l.split())) for l in open(sys.argv[1])]
bins = sys.argv[2:]
print("| executable | CPU / factor, 13 bodies: CV | 60 bodies: CV |")
print("|---|---|---|")
for i, b in enumerate(bins):
    cv = []
    for k, w in ((0, -2), (1, -1)):
        ratio = [r[w] / r[2 * i + k] for r in rows]
        cv.append(100 * statistics.stdev(ratio) / statistics.mean(ratio))
    print(f"| `{b}` | {cv[0]:.1f} % | {cv[1]:.1f} % |")
PY
