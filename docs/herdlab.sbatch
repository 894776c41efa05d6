#!/bin/bash
# herdlab on a Slurm cluster: one MPI rank per core, the experiment's database on rank 0's
# node-local disk (SQLite's WAL must not sit on a network file system), a snapshot of it
# on the shared file system every 10 minutes, and the results as one file at the end.
#
#   sbatch docs/herdlab.sbatch presets/generalization.json
#
# Submit the same command again after a time-out or a crash: it starts from the last
# snapshot and resumes the experiment from its last commit in it. When it is done, copy
# NAME-results.json to the machine that runs herdlab serve and load it there:
#   herdlab import NAME-results.json --db data/herdlab.db
#
#SBATCH --job-name=herdlab
#SBATCH --ntasks=64
#SBATCH --cpus-per-task=1
#SBATCH --time=24:00:00
#SBATCH --output=herdlab-%j.log
set -euo pipefail
spec="$1"
name="$(basename "$spec" .json)"
# $HERDLAB, else the build tree's herdlab in the submit folder, else the one on PATH (installed)
herdlab="${HERDLAB:-}"
[ -n "$herdlab" ] || { [ -x "$SLURM_SUBMIT_DIR/build/herdlab" ] && herdlab="$SLURM_SUBMIT_DIR/build/herdlab"; } || herdlab="$(command -v herdlab)"
saved="$SLURM_SUBMIT_DIR/$name.db"                   # the snapshot (shared file system)
live="${TMPDIR:-/tmp}/herdlab-$SLURM_JOB_ID/$name.db" # the live database: this node = rank 0's
mkdir -p "$(dirname "$live")"
[ -f "$saved" ] && cp "$saved" "$live"

# VACUUM INTO reads one consistent snapshot while herdlab goes on writing
snapshot() { rm -f "$saved.tmp" && sqlite3 "$live" "VACUUM INTO '$saved.tmp'" && mv "$saved.tmp" "$saved"; }
(while sleep 600; do snapshot || true; done) &
snapshots=$!
trap 'kill $snapshots 2>/dev/null; snapshot' EXIT

# rank 0 is the first task, on this node (srun's default block distribution); Open MPI
# built with PMIx, as Debian's is: --mpi=pmix. `mpirun "$herdlab" run ...` works as well.
srun --mpi=pmix "$herdlab" run "$spec" --db "$live" --out "$SLURM_SUBMIT_DIR/$name-results.json"
