#!/usr/bin/env bash
# HTTP benchmark (issue 5): wrk on loopback against a real `herdlab serve` whose two
# workers run trials. Reports requests/s and p99 latency of GET /experiments/{id} and
# GET /experiments at 64 connections, and the workers' trial throughput with and without
# that load, measured in the same run.
#   bash bench/http_bench.sh [seconds per phase, default 15]
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-15}
command -v wrk >/dev/null || { echo "installing wrk" >&2; apt-get install -y -qq wrk >/dev/null; }
[ -x build/herdlab ] || bash .ci/setup.sh

tmp=$(mktemp -d)
trap 'kill $(cat "$tmp/pid" 2>/dev/null) 2>/dev/null || true; rm -rf "$tmp"' EXIT
build/herdlab serve --port 0 --db "$tmp/h.db" 2> "$tmp/log" & echo $! > "$tmp/pid"
for _ in $(seq 100); do grep -q "serving on" "$tmp/log" && break; sleep 0.1; done
port=$(sed -n 's/.*serving on http:\/\/127.0.0.1:\([0-9]*\).*/\1/p' "$tmp/log")
base="http://127.0.0.1:$port"

# a long experiment keeps both workers busy (13 bodies per trial, 300 s each)
curl -sf -X POST "$base/experiments" -H 'Content-Type: application/json' \
  -d '{"kind":"ratio","name":"load","params":{"trials":1000,"duration":300}}' > /dev/null
for i in $(seq 20); do curl -sf -X POST "$base/experiments" -H 'Content-Type: application/json' \
  -d "{\"kind\":\"evaluation\",\"name\":\"listing $i\",\"params\":{\"trials\":1,\"duration\":1}}" > /dev/null; done
sleep 2

trials() { curl -sf "$base/metrics" | awk '/^herdlab_trials_done_total/ {print $2}'; }

# phase 1: no HTTP load
t0=$(trials); sleep "$secs"; t1=$(trials)
idle=$(echo "($t1 - $t0) / $secs" | bc -l)

# phase 2: wrk on two endpoints, 64 connections each half of the time
t2=$(trials)
wrk -t2 -c64 -d"$((secs / 2))s" --latency "$base/experiments/1" > "$tmp/one.txt"
wrk -t2 -c64 -d"$((secs - secs / 2))s" --latency "$base/experiments?limit=20" > "$tmp/list.txt"
t3=$(trials)
busy=$(echo "($t3 - $t2) / $secs" | bc -l)

summary() {
  local name=$1 file=$2
  printf '%-28s %10s req/s   p50 %8s   p99 %8s\n' "$name" \
    "$(awk '/Requests\/sec/ {print $2}' "$file")" \
    "$(awk '$1 == "50%" {print $2}' "$file")" "$(awk '$1 == "99%" {print $2}' "$file")"
}
echo "wrk -t2 -c64 on loopback, both workers running trials:"
summary "GET /experiments/{id}" "$tmp/one.txt"
summary "GET /experiments?limit=20" "$tmp/list.txt"
printf 'trials per second: idle %.2f, under load %.2f (ratio %.3f)\n' "$idle" "$busy" "$(echo "$busy / $idle" | bc -l)"
