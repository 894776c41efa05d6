#!/usr/bin/env bash
# The speed-up of `mpirun -np 2 herdlab run` over one rank, and its cost against one
# process with two threads, measured with hyperfine in one run (same machine, same spec).
#   bash bench/mpi_speedup.sh [RUNS]     (default 3 runs per command; installs hyperfine if missing)
# The spec mixes trials of 15 bodies with trials of 125 (generalization, m x n), so the
# ranks only finish together if they share the trials as they come.
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-3}"
command -v hyperfine >/dev/null || { echo "installing hyperfine" >&2; apt-get install -y -qq hyperfine >/dev/null; }
herdlab="$PWD/build/herdlab"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cat >"$work/sweep.json" <<'JSON'
{"kind": "generalization", "seed": 11,
 "params": {"controllers": ["A+P"], "scenarios": ["combined"], "shepherds": [5, 15, 25],
            "elements": [10, 50, 100], "trials": 8, "duration": 300}}
JSON
cat >"$work/evolution.json" <<'JSON'
{"kind": "evolution", "seed": 11,
 "params": {"generations": 6, "population": 10, "trials": 3, "duration": 300, "runs": 1, "post_evaluations": 10}}
JSON
mpirun=(mpirun --oversubscribe --allow-run-as-root)
for spec in sweep evolution; do
  db="$work/$spec.db"
  hyperfine --runs "$runs" --prepare "rm -f $db $db-wal $db-shm $db-lock" --export-markdown "$work/$spec.md" \
    -n "1 rank" "${mpirun[*]} -np 1 $herdlab run $work/$spec.json --db $db" \
    -n "2 ranks" "${mpirun[*]} -np 2 $herdlab run $work/$spec.json --db $db" \
    -n "1 process, 2 threads" "$herdlab run $work/$spec.json --db $db --threads 2" >&2
  echo "## $spec"
  cat "$work/$spec.md"
done
