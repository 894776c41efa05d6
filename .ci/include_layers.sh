#!/usr/bin/env bash
# jobs/ in one direction: each folder of jobs/ may include only the folders below it in
# this order (and itself); an include upwards, which is where a cycle between folders
# would start, fails with the file and the include. Run by .ci/run; takes a second.
#   bash .ci/include_layers.sh
set -euo pipefail
cd "$(dirname "$0")/.."
layers=(. stats spec storage estimate evolution results running service)
rank() {
  local i
  for i in "${!layers[@]}"; do [ "${layers[$i]}" = "$1" ] && { echo "$i"; return; }; done
  echo -1
}
bad=0
while IFS= read -r file; do
  case "$file" in
    jobs/include/herdlab/jobs/*) rel=${file#jobs/include/herdlab/jobs/} ;;
    *) rel=${file#jobs/src/} ;;
  esac
  from=$(dirname "$rel")
  from_rank=$(rank "$from")
  if [ "$from_rank" -lt 0 ]; then
    echo "include_layers: $file is in jobs/$from/, a folder the order does not name (.ci/include_layers.sh)" >&2
    bad=1
    continue
  fi
  while IFS= read -r inc; do
    to=$(dirname "$inc")
    to_rank=$(rank "$to")
    if [ "$to_rank" -lt 0 ] || [ "$to_rank" -gt "$from_rank" ]; then
      echo "include_layers: $file (jobs/$from) includes herdlab/jobs/$inc (jobs/$to), which is above it: ${layers[*]}" >&2
      bad=1
    fi
  done < <(sed -n 's|^#include "herdlab/jobs/\([^"]*\)".*|\1|p' "$file")
done < <(find jobs/include/herdlab/jobs jobs/src -name '*.h' -o -name '*.cpp' -o -name '*.inc' | sort)
[ "$bad" = 0 ] && echo "include_layers: jobs/ folders include only downwards (${layers[*]})"
exit "$bad"
