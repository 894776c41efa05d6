#!/usr/bin/env bash
# How much faster a trial is with herdlab's own contacts in Enki's way ("contacts": "enki",
# the default) than with Box2D's ("contacts": "box2d", what builds up to 4ac8b3b simulated,
# bit for bit: the pinned trajectory hash of tests/simcore/engagement_test.cpp): the same
# binary, both run interleaved on the setups studies run, REPS times each. Prints, per setup,
# box2d time / enki time as the median of the repetitions with its min and max.
#   bash bench/contacts_speed.sh [REPS]      # REPS defaults to 3; about 2 min on 2 cores
set -euo pipefail
cd "$(dirname "$0")/.."
reps="${1:-3}"
bin="${HERDLAB:-build/herdlab}"
[ -x "$bin" ] || { echo "contacts_speed.sh: build herdlab first (cmake --build build)" >&2; exit 2; }
setups=(
  "A+P, m = 3, 5 + 5, 20 x 600 s, 1 thread|--shepherds 3 --active 5 --passive 5 --trials 20 --duration 600 --threads 1"
  "A+P, m = 3, 0 + 10, 20 x 600 s, 1 thread|--shepherds 3 --active 0 --passive 10 --trials 20 --duration 600 --threads 1"
  "A+P, m = 15, 25 + 25, 4 x 1500 s, 2 threads|--shepherds 15 --active 25 --passive 25 --trials 4 --duration 1500 --threads 2"
  "A+P, m = 25, 50 + 50, 2 x 300 s, 1 thread|--shepherds 25 --active 50 --passive 50 --trials 2 --duration 300 --threads 1"
)
seconds() {  # the wall time of one run, in seconds
  local t0 t1
  t0=$(date +%s%N)
  "$bin" simulate --controller A+P --seed 7 "$@" >/dev/null 2>&1
  t1=$(date +%s%N)
  awk -v a="$t0" -v b="$t1" 'BEGIN {printf "%.4f", (b - a) / 1e9}'
}
med() { printf '%s\n' "$@" | sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }
echo "$("$bin" --version 2>/dev/null | head -1): box2d contacts / enki contacts, $reps interleaved repetitions"
echo
echo "| setup | box2d | enki | ratio: median (min-max) |"
echo "|---|---|---|---|"
for s in "${setups[@]}"; do
  name=${s%%|*}
  read -r -a args <<<"${s#*|}"
  ratios=() box=() enki=()
  for ((r = 0; r < reps; r++)); do
    b=$(seconds "${args[@]}" --world '{"contacts": "box2d"}')
    e=$(seconds "${args[@]}" --world '{"contacts": "enki"}')
    box+=("$b") enki+=("$e")
    ratios+=("$(awk -v b="$b" -v e="$e" 'BEGIN {printf "%.3f", b / e}')")
  done
  lo=$(printf '%s\n' "${ratios[@]}" | sort -g | head -1)
  hi=$(printf '%s\n' "${ratios[@]}" | sort -g | tail -1)
  printf "| %s | %.2f s | %.2f s | %.2fx (%.2f-%.2f) |\n" "$name" "$(med "${box[@]}")" "$(med "${enki[@]}")" "$(med "${ratios[@]}")" "$lo" "$hi"
done
