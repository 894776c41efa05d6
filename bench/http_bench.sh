#!/usr/bin/env bash
# HTTP benchmark: wrk on loopback against a real `herdlab serve` whose two
# workers run trials. Reports requests/s and p99 latency of GET /experiments/{id} and
# GET /experiments at 64 connections, and the workers' trial throughput with and without
# that load, measured in the same run.
#   bash bench/http_bench.sh [seconds per phase, default 15]
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-15}
nice_http=${2:-0}
command -v wrk >/dev/null || { echo "installing wrk" >&2; apt-get install -y -qq wrk >/dev/null; }
[ -x build/herdlab ] || bash .ci/setup.sh

tmp=$(mktemp -d)
trap 'kill $(cat "$tmp/pid" 2>/dev/null) 2>/dev/null || true; rm -rf "$tmp"' EXIT
build/herdlab serve --port 0 --db "$tmp/h.db" --http-nice "$nice_http" 2> "$tmp/log" & echo $! > "$tmp/pid"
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
# the server's own p99 for a route between two /metrics snapshots (bucket upper bound)
buckets() { curl -sf "$base/metrics" | { grep "^herdlab_http_request_duration_seconds_bucket{route=\"$1\"" || true; } | sed 's/.*le="\([^"]*\)"} \(.*\)/\1 \2/'; }
server_p99() {  # $1: before file, $2: after file
  paste "$1" "$2" | awk '{le[NR]=$1; d[NR]=$4-$2} END {total=d[NR]; for (i=1;i<=NR;i++) if (d[i] >= 0.99*total) {print le[i] * 1000 " ms"; exit}}'
}

# phase 1: no HTTP load
t0=$(trials); sleep "$secs"; t1=$(trials)
idle=$(echo "($t1 - $t0) / $secs" | bc -l)

# phase 2: wrk on two endpoints, 64 connections each half of the time
t2=$(trials)
# the load generator runs niced: on a real deployment the clients are elsewhere
curl -sf "$base/experiments/1" > /dev/null; curl -sf "$base/experiments?limit=20" > /dev/null  # both histograms exist
buckets "/experiments/{id}" > "$tmp/b1"; buckets "/experiments" > "$tmp/b3"
nice -n "${wrk_nice:-19}" wrk -t1 -c64 -d"$((secs / 2))s" --latency "$base/experiments/1" > "$tmp/one.txt"
buckets "/experiments/{id}" > "$tmp/b2"
nice -n "${wrk_nice:-19}" wrk -t1 -c64 -d"$((secs - secs / 2))s" --latency "$base/experiments?limit=20" > "$tmp/list.txt"
buckets "/experiments" > "$tmp/b4"
t3=$(trials)
busy=$(echo "($t3 - $t2) / $secs" | bc -l)

summary() {
  local name=$1 file=$2 before=$3 after=$4
  printf '%-28s %10s req/s   client p50 %8s  p99 %8s   server p99 <= %s\n' "$name" \
    "$(awk '/Requests\/sec/ {print $2}' "$file")" \
    "$(awk '$1 == "50%" {print $2}' "$file")" "$(awk '$1 == "99%" {print $2}' "$file")" "$(server_p99 "$before" "$after")"
}
echo "wrk -t1 -c64 (nice ${wrk_nice:-19}) on loopback, both workers running trials, connection threads at nice $nice_http:"
summary "GET /experiments/{id}" "$tmp/one.txt" "$tmp/b1" "$tmp/b2"
summary "GET /experiments?limit=20" "$tmp/list.txt" "$tmp/b3" "$tmp/b4"
printf 'trials per second: idle %.2f, under load %.2f (ratio %.3f)\n' "$idle" "$busy" "$(echo "$busy / $idle" | bc -l)"
