#!/usr/bin/env bash
# Paper Fig. 7: fine-tune every neural controller for 10 desired poses that all
# of them fail (or, where fewer than 10 are failed by all, those failed by the
# most models), and report SR and TS after 1 and 3 fine-tuning steps.
#   [FINETUNE_LR=1e-4] [THREADS=0] bench/fig7_finetune.sh MODELS_DIR OUT_DIR [HYPERSERVO]
# Candidate desired poses come from 2,000 seeded episodes; MODELS_DIR holds
# apriltag_{fcn,densenet,ae,hpn}.hsm. Each fine-tuning step is one DAgger epoch
# with the desired pose held: 10,000 steps collected by the learner alone and
# labelled by the teacher, then 500 batches of 512 with the relative loss the
# models were trained with. SR and TS come from the same 500 episodes (seed 99:
# random initial poses spread over the chosen desired poses) before and after.
set -euo pipefail
models=$1
out=$2
hs=${3:-./build/app/hyperservo}
mkdir -p "$out"
archs="fcn densenet ae hpn"
for a in $archs; do
  "$hs" eval --controller "$a" --model "$models/apriltag_$a.hsm" --trials 2000 --seed 2024 \
    --progress none --out "$out/before_$a" > /dev/null
done
python3 - "$out" $archs <<'PY'
import json, sys
out, archs = sys.argv[1], sys.argv[2:]
failures = {}  # episode index -> the models that fail it
for a in archs:
    for l in open(f"{out}/before_{a}/episodes.jsonl"):
        r = json.loads(l)
        if not r["success"]:
            failures.setdefault(r["index"], []).append(a)
poses = [json.loads(l) for l in open(f"{out}/before_{archs[0]}/episodes.jsonl")]
# The desired poses failed by the most models (every model, where there are 10 such).
chosen = sorted(failures, key=lambda i: (-len(failures[i]), i))[:10]
if not chosen:
    sys.exit("no model fails any of the candidate episodes: nothing to fine-tune for")
print(f"{sum(len(f) == len(archs) for f in failures.values())} desired poses failed by every model; using episodes "
      + ", ".join(f"{i} (failed by {'+'.join(failures[i])})" for i in chosen))
json.dump({"poses": [poses[i]["oMd"] for i in chosen], "episodes": chosen,
           "failed_by": {str(i): failures[i] for i in chosen}}, open(f"{out}/desired_poses.json", "w"))
PY
for a in $archs; do
  "$hs" eval --controller "$a" --model "$models/apriltag_$a.hsm" --desired-poses "$out/desired_poses.json" \
    --trials 500 --seed 99 --progress none --out "$out/held_before_$a" > /dev/null
  "$hs" train controller --init "$models/apriltag_$a.hsm" --arch "$a" --desired-poses "$out/desired_poses.json" \
    --epochs 3 --eval-every 1 --eval-trials 500 --validation-seed 99 --final-lr-ratio 1 \
    --lr "${FINETUNE_LR:-1e-4}" --beta0 0 --loss relative --threads "${THREADS:-0}" --progress none --out "$out/finetune_$a" > /dev/null
done
python3 - "$out" $archs <<'PY'
import json, sys
out, archs = sys.argv[1], sys.argv[2:]
lines = ["| Controller | SR before (%) | TS before | SR after 1 step (%) | TS after 1 step | SR after 3 steps (%) | TS after 3 steps |",
         "| --- | --- | --- | --- | --- | --- | --- |"]
for a in archs:
    before = json.load(open(f"{out}/held_before_{a}/summary.json"))
    log = [json.loads(l) for l in open(f"{out}/finetune_{a}/log.jsonl")]
    e1, e3 = log[0], log[2]
    ts = lambda r: "—" if r.get("ts_mean") is None else f"{r['ts_mean']:.1f}"  # null: no success
    lines.append(f"| {a} | {100*before['success_rate']:.1f} | {ts(before)} | {100*e1['success_rate']:.1f} | {ts(e1)} | {100*e3['success_rate']:.1f} | {ts(e3)} |")
open(f"{out}/fig7.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
