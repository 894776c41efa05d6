#!/usr/bin/env bash
# Speed of this tree's herdlab against the build of another revision, on the setups that
# studies run, both binaries interleaved in one run (the machine is shared and noisy: a
# ratio measured side by side means more than two times measured apart).
#   bash bench/compare.sh [REV] [REPS]
# REV: the revision to compare with (default 427f21a, the commit before the speed-up of
# the simulation); REPS: repetitions of each setup (default 5). It builds REV once in a
# worktree beside this tree (../herdlab-compare-REV, Release, the herdlab target only)
# and uses this tree's build/herdlab (build it first). For each setup it prints the ratio
# old time / new time (> 1: this tree is faster) as the median of the repetitions with
# their min and max, and the median times. Both binaries must resolve the same default
# world (the random walk's default changed at 427f21a); an older REV is refused.
set -euo pipefail
cd "$(dirname "$0")/.."
rev="${1:-427f21a}"
reps="${2:-5}"
me=compare.sh
# shellcheck source=bench/old_build.sh
source bench/old_build.sh  # (the working directory is the tree's root)

world() { "$1" simulate --trials 1 --duration 1 | grep -o '"wheel_noise_std": [0-9.]*'; }
if [ "$(world "$old")" != "$(world "$new")" ]; then
  echo "compare.sh: $sha resolves another default world than this tree; compare with 427f21a or later" >&2
  exit 2
fi

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
# seconds one command takes (its output is thrown away)
elapsed() {
  local t0 t1
  t0=$(date +%s%N)
  "$@" >/dev/null 2>"$work/err" || { cat "$work/err" >&2; exit 1; }
  t1=$(date +%s%N)
  awk -v a="$t0" -v b="$t1" 'BEGIN {printf "%.4f\n", (b - a) / 1e9}'
}
# median, min and max of the numbers on stdin
stats() { sort -g | awk '{a[NR]=$1} END {m = (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2; printf "%.2f %.2f %.2f\n", m, a[1], a[NR]}'; }

declare -a names commands
names+=("A+P, m = 3, 5 + 5, 20 x 600 s, 1 thread")
commands+=("simulate --controller A+P --shepherds 3 --active 5 --passive 5 --trials 20 --duration 600 --threads 1 --seed 11")
names+=("A+P, m = 3, 0 + 10, 20 x 600 s, 1 thread")
commands+=("simulate --controller A+P --shepherds 3 --active 0 --passive 10 --trials 20 --duration 600 --threads 1 --seed 11")
names+=("A+P, m = 25, 50 + 50, 2 x 300 s, 1 thread")
commands+=("simulate --controller A+P --shepherds 25 --active 50 --passive 50 --trials 2 --duration 300 --threads 1 --seed 11")
names+=("one default evolution generation (20 x 20 x 600 s), 2 threads")
commands+=("evolve --generations 1 --runs 1 --population 20 --trials 20 --duration 600 --post-evaluations 1 --threads 2 --seed 11")

echo "herdlab $sha (old) against this tree (new), $reps repetitions each, interleaved"
echo
echo "| setup | old ÷ new (median) | min | max | old s | new s |"
echo "|---|---|---|---|---|---|"
for k in "${!names[@]}"; do
  : >"$work/ratios"; : >"$work/old"; : >"$work/new"
  for ((r = 0; r < reps; r++)); do
    # alternate which runs first, so neither always gets the cooler cache or the quieter moment
    # shellcheck disable=SC2086
    if ((r % 2 == 0)); then to=$(elapsed "$old" ${commands[k]}); tn=$(elapsed "$new" ${commands[k]});
    else tn=$(elapsed "$new" ${commands[k]}); to=$(elapsed "$old" ${commands[k]}); fi
    echo "$to" >>"$work/old"; echo "$tn" >>"$work/new"
    awk -v a="$to" -v b="$tn" 'BEGIN {printf "%.4f\n", a / b}' >>"$work/ratios"
  done
  read -r med lo hi < <(stats <"$work/ratios")
  read -r om _ _ < <(stats <"$work/old")
  read -r nm _ _ < <(stats <"$work/new")
  echo "| ${names[k]} | **$med** | $lo | $hi | $om | $nm |"
done

# this tree's scaling: trials per second with 2 threads over 1 (the same 40 trials)
: >"$work/ratios"
cmd="simulate --controller A+P --shepherds 3 --active 5 --passive 5 --trials 40 --duration 600 --seed 11"
for ((r = 0; r < reps; r++)); do
  # shellcheck disable=SC2086
  t1=$(elapsed "$new" $cmd --threads 1); t2=$(elapsed "$new" $cmd --threads 2)
  awk -v a="$t1" -v b="$t2" 'BEGIN {printf "%.4f\n", a / b}' >>"$work/ratios"
done
read -r med lo hi < <(stats <"$work/ratios")
# the machine's own ceiling: two processes of one thread each, side by side, against one
# alone (the same 40 trials each: their throughput over one's, with nothing shared)
: >"$work/pairs"
# shellcheck disable=SC2086
both() {
  "$new" $cmd --threads 1 >/dev/null &
  local p=$! rc=0
  "$new" $cmd --threads 1 >/dev/null || rc=$?
  wait "$p" && return "$rc"
}
for ((r = 0; r < reps; r++)); do
  # shellcheck disable=SC2086
  t1=$(elapsed "$new" $cmd --threads 1); t2=$(elapsed both)
  awk -v a="$t1" -v b="$t2" 'BEGIN {printf "%.4f\n", 2 * a / b}' >>"$work/pairs"
done
read -r pmed plo phi < <(stats <"$work/pairs")
echo
echo "| this tree's scaling, trials per second | median | min | max |"
echo "|---|---|---|---|"
echo "| 2 threads ÷ 1 thread (40 x 600 s, 5 + 5) | **$med** | $lo | $hi |"
echo "| 2 processes of 1 thread ÷ 1 (the machine's ceiling) | **$pmed** | $plo | $phi |"
