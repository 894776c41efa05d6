#!/usr/bin/env bash
# Runs the seven quick presets with `herdlab run`, one after another, into one database,
# and records each run's wall time. docs/reproduction.md is made from its output:
#   bash docs/reproduce.sh [OUT_DIR]      (default build/reproduction; about 1 min here)
# then `node web/scripts/reproduction.mjs OUT_DIR` exports the plots and the tables.
#   bash docs/reproduce.sh --full [OUT_DIR]   (default build/reproduction-full)
# runs the sweeps at the published scale instead (presets/ratio.json, presets/speed.json,
# docs/full/noise-20.json, docs/full/generalization.json: about 12 min here), for
# `node web/scripts/reproduction.mjs --full` and docs/reproduction-full.md.
set -euo pipefail
cd "$(dirname "$0")/.."
full=0
if [ "${1:-}" = "--full" ]; then full=1; shift; fi
if [ $full = 1 ]; then
  out="${1:-build/reproduction-full}"
  specs=(ratio=presets/ratio.json speed=presets/speed.json noise=docs/full/noise-20.json
         generalization=docs/full/generalization.json)
else
  out="${1:-build/reproduction}"
  specs=()
  for name in evolution-A evolution-P evolution-AP generalization ratio speed noise; do specs+=("$name=presets/quick/$name.json"); done
fi
mkdir -p "$out"
herdlab=build/herdlab
: >"$out/times.tsv"
for entry in "${specs[@]}"; do
  name="${entry%%=*}" spec="${entry#*=}"
  start=$(date +%s.%N)
  "$herdlab" run "$spec" --db "$out/reproduction.db" --threads 2 \
    --csv "$out/$name" --out "$out/$name.json" >/dev/null 2>"$out/$name.log"
  end=$(date +%s.%N)
  awk -v n="$name" -v s="$start" -v e="$end" 'BEGIN { printf "%s\t%.1f\n", n, e - s }' | tee -a "$out/times.tsv"
done
