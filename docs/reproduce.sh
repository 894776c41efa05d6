#!/usr/bin/env bash
# Runs the seven quick presets with `herdlab run`, one after another, into one database,
# and records each run's wall time. docs/reproduction.md is made from its output:
#   bash docs/reproduce.sh [OUT_DIR]      (default build/reproduction)
# then `node web/scripts/reproduction.mjs OUT_DIR` exports the plots and the tables.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-build/reproduction}"
mkdir -p "$out"
herdlab=build/herdlab
: >"$out/times.tsv"
for name in evolution-A evolution-P evolution-AP generalization ratio speed noise; do
  start=$(date +%s.%N)
  "$herdlab" run "presets/quick/$name.json" --db "$out/reproduction.db" --threads 2 \
    --csv "$out/$name" --out "$out/$name.json" >/dev/null
  end=$(date +%s.%N)
  awk -v n="$name" -v s="$start" -v e="$end" 'BEGIN { printf "%s\t%.1f\n", n, e - s }' | tee -a "$out/times.tsv"
done
