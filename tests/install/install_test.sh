#!/usr/bin/env bash
# cmake --install into a temporary prefix, then the prefix moved elsewhere (nothing may
# depend on where it was installed) and `P/bin/herdlab serve` started from an unrelated
# folder: `/` must be the installed dashboard (a marker is added to the installed
# index.html, so the source tree's copy cannot pass), `/presets` the presets. Then the
# installed web/ is removed: `/` must be a 404, not the source tree's dashboard, so the
# installed binary never reads the source tree for it.
#   install_test.sh BUILD_DIR
set -euo pipefail
build="$1"
work="$(mktemp -d)"
server=""
cleanup() { [ -n "$server" ] && kill "$server" 2>/dev/null; wait 2>/dev/null; rm -rf "$work"; }
trap cleanup EXIT

cmake --install "$build" --prefix "$work/installed" >/dev/null
mv "$work/installed" "$work/moved"
P="$work/moved"
for f in bin/herdlab share/herdlab/web/index.html share/herdlab/web/js/app.js share/herdlab/presets/quick/ratio.json \
         share/herdlab/herdlab.sbatch share/doc/herdlab/model.md share/doc/herdlab/docs/specs.md share/doc/herdlab/LICENSE; do
  [ -e "$P/$f" ] || { echo "not installed: $f" >&2; exit 1; }
done
[ ! -e "$P/share/herdlab/web/package.json" ] || { echo "installed web/package.json, which the page does not need" >&2; exit 1; }
echo "<!-- installed copy -->" >> "$P/share/herdlab/web/index.html"

# starts P/bin/herdlab serve from an unrelated folder; sets $port once it listens
serve() {
  mkdir -p "$work/elsewhere" && cd "$work/elsewhere"
  "$P/bin/herdlab" serve --port 0 --db "$work/h.db" --workers 1 >"$work/log" 2>&1 &
  server=$!
  cd - >/dev/null
  port=""
  for _ in $(seq 1 300); do  # the line appears once it listens; 30 s at most
    port="$(sed -n 's|.*serving on http://127.0.0.1:\([0-9]*\).*|\1|p' "$work/log")"
    [ -n "$port" ] && return 0
    kill -0 "$server" 2>/dev/null || { cat "$work/log" >&2; exit 1; }
    sleep 0.1
  done
  echo "herdlab serve did not start" >&2; cat "$work/log" >&2; exit 1
}
stop() { kill "$server"; wait "$server" || true; server=""; }

serve
curl -sf "http://127.0.0.1:$port/" >"$work/index.html"
grep -q "<!-- installed copy -->" "$work/index.html" || { echo "/ is not the installed index.html" >&2; exit 1; }
curl -sf "http://127.0.0.1:$port/js/app.js" >/dev/null
curl -sf "http://127.0.0.1:$port/presets" >"$work/presets.json"
grep -q '"name":"ratio"' "$work/presets.json" || { echo "/presets lists no ratio preset" >&2; exit 1; }
curl -sf "http://127.0.0.1:$port/health" >"$work/health.json"
stop

rm -rf "$P/share/herdlab/web"
serve
code="$(curl -s -o /dev/null -w '%{http_code}' "http://127.0.0.1:$port/")"
[ "$code" = "404" ] || { echo "without its installed web/, / answered $code (the source tree's dashboard?)" >&2; exit 1; }
grep -q "no dashboard" "$work/log" || { echo "no note that there is no dashboard" >&2; cat "$work/log" >&2; exit 1; }
stop
echo "install test: passed"
