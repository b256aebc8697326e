#!/bin/bash
# One task of a sweep's array job: line L of the sweep file, shard K of its
# episodes (task id = L * SHARDS + K). Submitted by run_sweep.sh:
#
#   sbatch --array=0-$((LINES * SHARDS - 1)) sweep_task.sbatch SWEEP_FILE SHARDS OUT_DIR HYPERSERVO
#SBATCH --job-name=hyperservo-sweep
#SBATCH --cpus-per-task=1
#SBATCH --ntasks=1
set -euo pipefail
sweep=$1 shards=$2 out=$3 hyperservo=$4
task=${SLURM_ARRAY_TASK_ID:?not an array task}
line=$((task / shards + 1)) shard=$((task % shards))
entry=$(grep -v '^\s*\(#\|$\)' "$sweep" | sed -n "${line}p")
name=${entry%%:*}
args=${entry#*:}
mkdir -p "$out/$name"
# One core per task: LibTorch and llvmpipe on one thread each.
export OMP_NUM_THREADS=1 LP_NUM_THREADS=0
# shellcheck disable=SC2086  # the sweep line is a command line
exec "$hyperservo" $args --shard "$shard/$shards" --progress none --out "$out/$name/shard$shard"
