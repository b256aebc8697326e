#!/bin/bash
# After a sweep's array job: each line's shards merged into OUT_DIR/NAME.
#
#   sbatch --dependency=afterok:ARRAY_JOB sweep_merge.sbatch SWEEP_FILE SHARDS OUT_DIR HYPERSERVO
#SBATCH --job-name=hyperservo-merge
#SBATCH --cpus-per-task=1
set -euo pipefail
sweep=$1 shards=$2 out=$3 hyperservo=$4
grep -v '^\s*\(#\|$\)' "$sweep" | while IFS= read -r entry; do
  name=${entry%%:*}
  parts=()
  for k in $(seq 0 $((shards - 1))); do parts+=("$out/$name/shard$k"); done
  "$hyperservo" merge "${parts[@]}" --out "$out/$name/merged" > "$out/$name/merged.txt"
done
