#!/usr/bin/env bash
# Paper Fig. 7: fine-tune every neural controller for 10 desired poses that all
# of them fail, and report SR and TS after 1 and 3 fine-tuning steps.
#   [FINETUNE_LR=1e-4] bench/fig7_finetune.sh MODELS_DIR OUT_DIR [HYPERSERVO]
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
failed = None
for a in archs:
    rows = [json.loads(l) for l in open(f"{out}/before_{a}/episodes.jsonl")]
    mine = {r["index"]: r for r in rows if not r["success"]}
    failed = set(mine) if failed is None else failed & set(mine)
poses = [json.loads(l) for l in open(f"{out}/before_{archs[0]}/episodes.jsonl")]
chosen = sorted(failed)[:10]
print(f"{len(failed)} desired poses failed by every model; using episodes {chosen}")
json.dump({"poses": [poses[i]["oMd"] for i in chosen], "episodes": chosen}, open(f"{out}/desired_poses.json", "w"))
PY
for a in $archs; do
  "$hs" eval --controller "$a" --model "$models/apriltag_$a.hsm" --desired-poses "$out/desired_poses.json" \
    --trials 500 --seed 99 --progress none --out "$out/held_before_$a" > /dev/null
  "$hs" train controller --init "$models/apriltag_$a.hsm" --arch "$a" --desired-poses "$out/desired_poses.json" \
    --epochs 3 --eval-every 1 --eval-trials 500 --validation-seed 99 --final-lr-ratio 1 \
    --lr "${FINETUNE_LR:-1e-4}" --beta0 0 --loss relative --progress none --out "$out/finetune_$a" > /dev/null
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
    lines.append(f"| {a} | {100*before['success_rate']:.1f} | {before['ts_mean']:.1f} | {100*e1['success_rate']:.1f} | {e1['ts_mean']:.1f} | {100*e3['success_rate']:.1f} | {e3['ts_mean']:.1f} |")
open(f"{out}/fig7.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
