#!/bin/bash
# A sweep of eval runs (one per line of SWEEP_FILE: "NAME: eval ARGS") as a
# Slurm array job, each run split in SHARDS shards, then merged; or, with
# --one-process, the same runs one after another in this process, each on
# every core (--jobs). Prints the wall time of either.
#
#   bash bench/slurm/local_cluster.sh start
#   bash bench/slurm/run_sweep.sh bench/slurm/sweep_example.txt 4 runs/sweep-slurm
#   bash bench/slurm/run_sweep.sh bench/slurm/sweep_example.txt 4 runs/sweep-one --one-process
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
sweep=$(realpath "$1") shards=$2 out=$(realpath -m "$3") mode=${4:-slurm}
hyperservo=${HYPERSERVO:-$(realpath "$here/../../build/app/hyperservo")}
# The sweep's runs: its lines without comments and blank lines.
entries() { grep -v '^\s*\(#\|$\)' "$sweep"; }
lines=$(entries | wc -l)
mkdir -p "$out"
start=$(date +%s.%N)
if [ "$mode" = --one-process ]; then
  entries | while IFS= read -r entry; do
    name=${entry%%:*}
    # shellcheck disable=SC2086
    "$hyperservo" ${entry#*:} --jobs "$(nproc)" --progress none --out "$out/$name/merged" > "$out/$name.txt"
  done
else
  array=$(sbatch --parsable --array=0-$((lines * shards - 1)) --output="$out/slurm-%A_%a.out" \
    "$here/sweep_task.sbatch" "$sweep" "$shards" "$out" "$hyperservo")
  merge=$(sbatch --parsable --dependency=afterok:"$array" --output="$out/slurm-merge-%j.out" \
    "$here/sweep_merge.sbatch" "$sweep" "$shards" "$out" "$hyperservo")
  while squeue -h -j "$array,$merge" 2>/dev/null | grep -q .; do sleep 2; done
  state=$(sacct -n -X -j "$merge" -o State 2>/dev/null | head -1 | tr -d ' ' || true)
  if [ ! -s "$out/$(entries | head -1 | cut -d: -f1)/merged/summary.json" ]; then
    echo "run_sweep.sh: the merge did not finish ($state); see $out/slurm-*.out" >&2
    exit 1
  fi
fi
end=$(date +%s.%N)
printf '%s runs, %s: %.1f s wall\n' "$lines" "$( [ "$mode" = --one-process ] && echo "one process, --jobs $(nproc)" || echo "Slurm array of $((lines * shards)) tasks + merge")" \
  "$(awk -v a="$start" -v b="$end" 'BEGIN {print b - a}')"
entries | while IFS= read -r entry; do
  name=${entry%%:*}
  python3 -c "import json,sys; s=json.load(open(sys.argv[1])); print(f\"{sys.argv[2]}: SR {100*s['success_rate']:.1f} % ({s['successes']}/{s['trials']}), TS {'-' if s['ts_mean'] is None else format(s['ts_mean'], '.2f')}\")" \
    "$out/$name/merged/summary.json" "$name"
done
