#!/usr/bin/env bash
# How well `herdlab calibrate` follows this machine's speed: each round calibrates with each
# given executable (default: this tree's build; in turn, the order reversed every other
# round) and then times two fixed workloads on two threads, 24 trials of m 3, 5 + 5 and 6
# trials of m 10, 25 + 25 (1500 s each). A calibration that measures the machine's speed
# gives a steady ratio of each workload's CPU time to its factor for that size (13 and 60
# bodies); the ratio's coefficient of variation over the rounds is what the factor misses,
# the machine's own drift between the two included. The workloads' own CPU time, with no
# calibration, is the baseline.
#   bash bench/calibration_stability.sh [ROUNDS] [HERDLAB ...]   (about 20 s a round)
set -euo pipefail
usage() { echo "usage: bash bench/calibration_stability.sh [ROUNDS >= 2] [HERDLAB ...]" >&2; exit 2; }
rounds="${1:-8}"
[[ $rounds =~ ^[0-9]+$ && $rounds -ge 2 ]] || usage
shift || true
bins=()
for b in "$@"; do
  [ -x "$b" ] || { echo "calibration_stability.sh: no executable $b" >&2; exit 2; }
  bins+=("$(realpath "$b")")
done
cd "$(dirname "$0")/.."
[ ${#bins[@]} -gt 0 ] || bins=("$PWD/build/herdlab")
[ -x "${bins[0]}" ] || { echo "calibration_stability.sh: build this tree first (cmake --build build)" >&2; exit 2; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
sim=("${bins[0]}" simulate --controller A+P --duration 1500 --threads 2 --seed 20261216)
# CPU seconds (user + system) of one command; a failing command stops the script
cpu() {
  /usr/bin/time -f "%U %S" -o "$work/time" "$@" >/dev/null 2>"$work/err" || { cat "$work/err" >&2; return 1; }
  awk '{print $1 + $2}' "$work/time"
}
# the factors for 13 and 60 bodies (the calibration's first two sizes) of executable $1
factors() {
  "${bins[$1]}" calibrate --db "$work/$1.db" >"$work/cal.json" 2>"$work/err" || { cat "$work/err" >&2; return 1; }
  python3 -c 'import json, sys; f = json.load(open(sys.argv[1]))["factors"]; print(f[0], f[1])' "$work/cal.json"
}
: >"$work/rows"
for ((r = 0; r < rounds; r++)); do
  order=("${!bins[@]}")
  if ((r % 2)); then order=(); for ((i = ${#bins[@]} - 1; i >= 0; i--)); do order+=("$i"); done; fi
  declare -A f=()
  for i in "${order[@]}"; do f[$i]=$(factors "$i"); done
  row=""
  for i in "${!bins[@]}"; do row="$row ${f[$i]}"; done
  a=$(cpu "${sim[@]}" --shepherds 3 --active 5 --passive 5 --trials 24)
  b=$(cpu "${sim[@]}" --shepherds 10 --active 25 --passive 25 --trials 6)
  echo "round $((r + 1)):$row | 3+5+5: $a s, 10+25+25: $b s" >&2
  echo "$row $a $b" >>"$work/rows"
done
python3 - "$work/rows" "${bins[@]}" <<'PY'
import statistics, sys
rows = [list(map(float, l.split())) for l in open(sys.argv[1])]
bins = sys.argv[2:]
cv = lambda v: 100 * statistics.stdev(v) / statistics.mean(v)
print("| calibrated by | CPU / factor, 13 bodies: CV | 60 bodies: CV |")
print("|---|---|---|")
print(f"| (nothing: the workloads' CPU time) | {cv([r[-2] for r in rows]):.1f} % | {cv([r[-1] for r in rows]):.1f} % |")
for i, b in enumerate(bins):
    print(f"| `{b}` | {cv([r[-2] / r[2 * i] for r in rows]):.1f} % | {cv([r[-1] / r[2 * i + 1] for r in rows]):.1f} % |")
PY
