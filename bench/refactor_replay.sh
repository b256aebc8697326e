#!/bin/bash
# Replays fixed runs, to show that a change that should not alter behaviour (a
# refactoring) gives the same figures: three evaluations (the neural observer on
# unseen scenes, the AprilTag detector with PBVS-PnP, HPN-NC on true keypoints with
# noise; development seed 1) and tiny stage 1, 2 and 3 trainings on one thread.
# usage: bench/refactor_replay.sh OUTDIR   (from the repository root, build/ built);
# then diff two OUTDIR/figures.txt (the run folder names aside).
set -e
O=$1; rm -rf $O; mkdir -p $O
H=build/app/hyperservo
M=resources/models
$H eval --object charging_port --controller hpn --model $M/charging_port_hpn.hsm --observer neural \
  --observer-model $M/charging_port_observer.hsm --scene unseen --trials 16 --seed 1 --jobs 2 --progress none --out $O/eval_neural >/dev/null
$H eval --object apriltag --controller pbvs-pnp --observer apriltag --scene lab --trials 16 --seed 1 --jobs 2 --progress none --out $O/eval_apriltag >/dev/null
$H eval --object toy_horse --controller hpn --model $M/toy_horse_hpn.hsm --trials 40 --seed 1 --noise-px 1 --progress none --out $O/eval_gt >/dev/null
$H render --object apriltag --count 12 --seed 5 --out $O/data >/dev/null
$H train observer --object apriltag --dataset $O/data/annotations.json --epochs 2 --threads 1 --progress none --out $O/observer >/dev/null
$H train controller --object apriltag --arch hpn --epochs 2 --steps-per-epoch 400 --batches 10 --batch-size 64 --eval-every 1 --eval-trials 3 --threads 1 --progress none --out $O/controller >/dev/null
$H train e2e --controller-model $M/apriltag_hpn.hsm --observer-model $O/observer/best.hsm --dataset $O/data/annotations.json \
  --object apriltag --robot sim --epochs 1 --steps-per-epoch 24 --iterations 4 --nc-batch 16 --nc-rehearsal-steps 200 --threads 1 --progress none --out $O/e2e >/dev/null
# The figures, without wall times.
for f in $O/eval_*/episodes.jsonl; do echo "== $f"; /usr/bin/python3 -c "
import json,sys
for l in open('$f'):
    d=json.loads(l); [d.pop(k,None) for k in list(d) if 'second' in k or 'time' in k or k.endswith('_s') or k.endswith('ms')]
    print(json.dumps(d,sort_keys=True))"; done > $O/figures.txt
for f in $O/observer/log.jsonl $O/controller/log.jsonl $O/e2e/log.jsonl; do echo "== $f"; /usr/bin/python3 -c "
import json
for l in open('$f'):
    d=json.loads(l); [d.pop(k,None) for k in list(d) if 'second' in k or 'time' in k or k.endswith('_s') or k.endswith('ms') or k=='wall']
    print(json.dumps(d,sort_keys=True))"; done >> $O/figures.txt
wc -l $O/figures.txt
