# Sourced by bench/compare.sh and bench/model_check.sh: this tree's binary ($new) and the
# build of revision $rev ($old), built once in a worktree beside this tree
# (../herdlab-compare-SHA, Release, the herdlab target only). Needs $me (the script's name).
new="${HERDLAB_NEW:-$PWD/build/herdlab}"  # HERDLAB_NEW: another binary of this tree (e.g. a copy)
[ -x "$new" ] || { echo "$me: build this tree first (cmake --build build)" >&2; exit 2; }
sha="$(git rev-parse --short "$rev^{commit}")" || { echo "$me: no revision $rev" >&2; exit 2; }
tree="$(cd .. && pwd)/herdlab-compare-$sha"
old="$tree/build/herdlab"
if [ ! -x "$old" ]; then
  [ -d "$tree" ] || git worktree add --detach "$tree" "$sha" >&2
  # older revisions call the benchmarks option HERDLAB_BUILD_BENCHMARKS, newer ones HERDLAB_BENCHMARKS
  cmake -S "$tree" -B "$tree/build" -DCMAKE_BUILD_TYPE=Release -DHERDLAB_BUILD_TESTS=OFF \
        -DHERDLAB_BUILD_BENCHMARKS=OFF -DHERDLAB_BENCHMARKS=OFF -DHERDLAB_MPI=OFF >/dev/null
  cmake --build "$tree/build" -j2 --target herdlab >&2
fi
