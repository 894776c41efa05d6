#!/usr/bin/env bash
# herdlab against an independent implementation of its model on Enki, the published study's
# simulator (bench/enki/herdlab_enki.cpp): the same cells, trials and seed in both, compared
# in distribution (the two never agree bit for bit).
#   bash bench/enki_compare.sh [-t TRIALS] [-d DURATION] [-m "MU ..."] [-s SEED] [-j THREADS] [-c DIR] [CELL ...]
# CELL is CONTROLLER:M:NA+NP, e.g. A+P:3:0+10 (a controller name or 8 comma-separated values).
# By default the nine cells {A, P, A+P} x {10 + 0, 5 + 5, 0 + 10} at m = 3, and m = 5 with
# 0 + 50 and m = 10 with 0 + 30 for each controller; each at every passive friction MU
# (default "2.5 10 25"; herdlab's world passive.mu, Enki's dryFrictionCoefficient).
# TRIALS defaults to 20, DURATION to 1500 s, SEED to 1, THREADS to 2 (herdlab's threads,
# herdlab_enki's worker processes). It uses build/herdlab and build/bench/herdlab_enki (or
# $HERDLAB and $HERDLAB_ENKI); herdlab_enki is built only where Enki is installed
# (libenki-dev, bench/CMakeLists.txt), and this script installs nothing: without it, it
# says so and exits 2. Prints a Markdown table, mean success with its 95 % Wilson interval
# over trials x elements, on stdout; a cell agrees when the two means differ by at most
# 0.05 or their intervals overlap. Exits 1 if a cell does not agree. Each side's median
# completion time follows (a trial that never completed counts as later than any, so
# "never" when fewer than half completed, as herdlab's own tables say it). -c DIR keeps Enki's
# per-trial outcomes in DIR, named by cell, friction, trials, duration, seed and a checksum of
# herdlab_enki, and reads them from there the next time: Enki's side does not change with
# herdlab, and it is the slow one. With the defaults
# 45 cells, about 12 min on 2 cores (15 cells x 10 trials at one mu took 3.6 min with -j 1).
set -euo pipefail
cd "$(dirname "$0")/.."
me=enki_compare.sh
trials=20 duration=1500 mus="2.5 10 25" seed=1 threads=2 cache=""
usage() { sed -n '5,5p' "$0" | sed 's/^#  *//' >&2; exit 2; }
while getopts "t:d:m:s:j:c:h" opt; do
  case $opt in
    t) trials=$OPTARG ;;
    d) duration=$OPTARG ;;
    m) mus=$OPTARG ;;
    s) seed=$OPTARG ;;
    j) threads=$OPTARG ;;
    c) cache=$OPTARG ;;
    *) usage ;;
  esac
done
shift $((OPTIND - 1))

herdlab="${HERDLAB:-build/herdlab}"
enki="${HERDLAB_ENKI:-build/bench/herdlab_enki}"
if [ ! -x "$herdlab" ]; then
  echo "$me: $herdlab is not built (bash .ci/setup.sh, or cmake --build build)" >&2
  exit 2
fi
if [ ! -x "$enki" ]; then
  echo "$me: $enki is not built. It needs Enki's headers and library (Debian: apt-get install libenki-dev);" >&2
  echo "$me: then reconfigure and build it: cmake -S . -B build && cmake --build build --target herdlab_enki" >&2
  exit 2
fi

cells=("$@")
if [ ${#cells[@]} -eq 0 ]; then
  for c in A P A+P; do for e in 10+0 5+5 0+10; do cells+=("$c:3:$e"); done; done
  for c in A P A+P; do cells+=("$c:5:0+50" "$c:10:0+30"); done
fi
for cell in "${cells[@]}"; do
  [[ $cell =~ ^([^:]+):([0-9]+):([0-9]+)\+([0-9]+)$ ]] || { echo "$me: a cell is CONTROLLER:M:NA+NP, not '$cell'" >&2; exit 2; }
done

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
now() { date +%s%N; }
secs() { awk -v a="$1" -v b="$2" 'BEGIN {printf "%.1f", (b - a) / 1e9}'; }
start=$(now)
h_total=0 e_total=0

echo "herdlab ($herdlab) against Enki ($enki): $trials trials x $duration s per cell, seed $seed"
echo
echo "| controller | m | n_a + n_p | mu | herdlab success (95 % interval) | Enki success (95 % interval) | difference | agree | median completion, herdlab / Enki |"
echo "|---|---|---|---|---|---|---|---|---|"
status=0
for cell in "${cells[@]}"; do
  [[ $cell =~ ^([^:]+):([0-9]+):([0-9]+)\+([0-9]+)$ ]]
  c=${BASH_REMATCH[1]} m=${BASH_REMATCH[2]} na=${BASH_REMATCH[3]} np=${BASH_REMATCH[4]}
  for mu in $mus; do
    echo "$me: $c, m = $m, $na + $np, mu $mu" >&2
    t0=$(now)
    "$herdlab" simulate --controller "$c" --shepherds "$m" --active "$na" --passive "$np" --duration "$duration" \
      --trials "$trials" --seed "$seed" --threads "$threads" --world "{\"passive\": {\"mu\": $mu}}" \
      >"$work/herdlab.json" 2>"$work/herdlab.err" || { cat "$work/herdlab.err" >&2; exit 1; }
    t1=$(now)
    kept=""
    if [ -n "$cache" ]; then
      mkdir -p "$cache"
      [ -n "${enki_sum:-}" ] || enki_sum=$(cksum <"$enki" | cut -d' ' -f1)
      kept="$cache/${c//+/p}-m$m-$na+$np-mu$mu-t$trials-d$duration-s$seed-$enki_sum.csv"
    fi
    if [ -n "$kept" ] && [ -s "$kept" ]; then
      cp "$kept" "$work/enki.csv"
    else
      "$enki" --controller "$c" --shepherds "$m" --active "$na" --passive "$np" --duration "$duration" \
        --trials "$trials" --seed "$seed" --threads "$threads" --mu "$mu" \
        >"$work/enki.csv" 2>"$work/enki.err" || { cat "$work/enki.err" >&2; exit 1; }
      [ -z "$kept" ] || cp "$work/enki.csv" "$kept"
    fi
    t2=$(now)
    h_total=$(awk -v s="$h_total" -v a="$t0" -v b="$t1" 'BEGIN {print s + (b - a) / 1e9}')
    e_total=$(awk -v s="$e_total" -v a="$t1" -v b="$t2" 'BEGIN {print s + (b - a) / 1e9}')
    # herdlab's summary: the top-level "mean_success" (the trials' rows say "success")
    h=$(grep -o '"mean_success": [-0-9.eE+]*' "$work/herdlab.json" | head -1 | awk '{print $2}')
    e=$(awk -F, 'NR > 1 {s += $2; n++} END {if (n) printf "%.6f", s / n}' "$work/enki.csv")
    hm=$(grep -o '"median_completion_time": [-0-9.eEnul+]*' "$work/herdlab.json" | head -1 | awk '{print $2}')
    [ "$hm" = null ] && hm=never || hm=$(awk -v x="$hm" 'BEGIN {printf "%.0f s", x}')
    # Enki's median: never-completed trials sort last (as +infinity)
    em=$(awk -F, 'NR > 1 {t[n++] = ($3 == "" ? 1e300 : $3)} END {
           for (i = 1; i < n; i++) { x = t[i]; for (j = i - 1; j >= 0 && t[j] > x; j--) t[j + 1] = t[j]; t[j + 1] = x }
           m = n % 2 ? t[(n - 1) / 2] : (t[n / 2 - 1] + t[n / 2]) / 2
           if (m >= 1e299) print "never"; else printf "%.0f s", m }' "$work/enki.csv")
    rows=$(($(wc -l <"$work/enki.csv") - 1))
    if [ -z "$h" ] || [ -z "$e" ] || [ "$rows" -ne "$trials" ]; then
      echo "$me: could not read the outcomes of $cell at mu $mu" >&2
      exit 1
    fi
    awk -v c="$c" -v m="$m" -v na="$na" -v np="$np" -v mu="$mu" -v h="$h" -v e="$e" -v hm="$hm" -v em="$em" \
        -v n="$((trials * (na + np)))" '
      # the 95 % Wilson interval of a proportion p over n Bernoulli draws
      function wilson(p, n, which,    z, d, centre, half) {
        z = 1.96; d = 1 + z * z / n
        centre = (p + z * z / (2 * n)) / d
        half = z * sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
        if (which < 0) return centre - half < 0 ? 0 : centre - half
        return centre + half > 1 ? 1 : centre + half
      }
      BEGIN {
        hl = wilson(h, n, -1); hh = wilson(h, n, 1); el = wilson(e, n, -1); eh = wilson(e, n, 1)
        diff = e - h
        if (diff > -0.0005 && diff < 0.0005) diff = 0  # (no "-0.000")
        ok = (diff <= 0.05 + 1e-9 && diff >= -0.05 - 1e-9) || (hl <= eh && el <= hh)
        printf "| %s | %s | %s + %s | %s | %.3f (%.3f to %.3f) | %.3f (%.3f to %.3f) | %+.3f | %s | %s / %s |\n",
               c, m, na, np, mu, h, hl, hh, e, el, eh, diff, ok ? "yes" : "**no**", hm, em
        exit !ok
      }' || status=1
    echo "$me:   herdlab $(secs "$t0" "$t1") s, Enki $(secs "$t1" "$t2") s" >&2
  done
done
echo
awk -v a="$start" -v b="$(now)" -v h="$h_total" -v e="$e_total" -v j="$threads" \
  'BEGIN {printf "took %.1f min with -j %s (herdlab %.0f s, Enki %.0f s of it)\n", (b - a) / 6e10, j, h, e}'
exit $status
