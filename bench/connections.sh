#!/usr/bin/env bash
# Connections at scale: a real `herdlab serve` (this tree's build, and the build of
# revision REV for comparison) with 5,000 idle keep-alive connections and 1,000 event
# streams of a running experiment open at once, all on loopback. Prints the server's
# threads and resident memory before, with the idle ones, and with the streams too, and
# the time /health takes among them.
#   bash bench/connections.sh [REV, default 11ee12a] [IDLE, default 5000] [STREAMS, default 1000]
set -euo pipefail
cd "$(dirname "$0")/.."
me=bench/connections.sh
rev=${1:-11ee12a}
n_idle=${2:-5000}
n_streams=${3:-1000}
source bench/old_build.sh  # $new, $old
ulimit -n "$(ulimit -Hn)"
(( $(ulimit -n) > n_idle + n_streams + 100 )) || { echo "$me: the open-file limit ($(ulimit -n)) is too low" >&2; exit 2; }

status() { awk -v k="$2:" '$1 == k {print $2}' "/proc/$1/status"; }

measure() {  # $1: label, $2: binary
  local tmp pid port base id fds=()
  tmp=$(mktemp -d)
  "$2" serve --port 0 --db "$tmp/h.db" --max-connections $((n_idle + n_streams + 50)) 2> "$tmp/log" &
  pid=$!
  for _ in $(seq 200); do grep -q "serving on" "$tmp/log" && break; sleep 0.1; done
  port=$(sed -n 's/.*serving on http:\/\/127.0.0.1:\([0-9]*\).*/\1/p' "$tmp/log")
  base="http://127.0.0.1:$port"
  id=$(curl -sf -X POST "$base/experiments" -H 'Content-Type: application/json' \
         -d '{"kind":"ratio","params":{"trials":1000,"duration":1500}}' | sed -n 's/.*"id":\([0-9]*\).*/\1/p')
  sleep 1
  local t0 r0 t1 r1 t2 r2
  t0=$(status $pid Threads); r0=$(status $pid VmRSS)
  for _ in $(seq "$n_idle"); do
    exec {fd}<>"/dev/tcp/127.0.0.1/$port"
    printf 'GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n' >&$fd
    fds+=("$fd")
  done
  sleep 2
  t1=$(status $pid Threads); r1=$(status $pid VmRSS)
  for _ in $(seq "$n_streams"); do
    exec {fd}<>"/dev/tcp/127.0.0.1/$port"
    printf 'GET /experiments/%s/events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n' "$id" >&$fd
    fds+=("$fd")
  done
  sleep 3
  t2=$(status $pid Threads); r2=$(status $pid VmRSS)
  local health
  health=$(curl -s -o /dev/null -w '%{http_code} in %{time_total} s' --max-time 30 "$base/health" || echo "no answer")
  printf '| %s | %s / %s kB | %s / %s kB | %s / %s kB | %.1f | %s |\n' "$1" "$t0" "$r0" "$t1" "$r1" "$t2" "$r2" \
    "$(echo "($r2 - $r0) * 1024 / ($n_idle + $n_streams)" | bc -l)" "$health"
  for fd in "${fds[@]}"; do exec {fd}>&-; done
  kill "$pid"; wait "$pid" 2>/dev/null || true
  rm -rf "$tmp"
}

echo "| build | threads / memory at start | with $n_idle idle | and $n_streams event streams | bytes per connection | /health among them |"
echo "|---|---|---|---|---|---|"
measure "$rev (a thread per connection)" "$old"
measure "this tree" "$new"
