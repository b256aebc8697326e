#!/usr/bin/env bash
# Issue 31's benchmarks of the any-object controller, on its test seeds
# (bench/SEEDS.md), ground-truth keypoints, simulation protocol:
#   bench/any_object.sh unseen MODEL OUT     200 unseen procedural objects x 5 episodes (objects 1003000.., seed 1003),
#                                            the model and the teacher (pbvs-centroid-scaled) on the same episodes
#   bench/any_object.sh paper MODEL OUT      500 episodes (seed 1004) on each paper object: the model, and that
#                                            object's shipped HPN-NC (resources/models/OBJECT_hpn.hsm)
#   bench/any_object.sh finetune MODEL OBJECT OUT   --init fine-tuning on OBJECT, then its 500-episode bench
# OUT/table.md holds the rows; each row's run folder sits beside it.
set -euo pipefail
bin=${HYPERSERVO:-build/app/hyperservo}
what=$1
shift
row() {  # label summary.json [key] -> one Markdown row
  python3 - "$@" <<'PY'
import json, sys
label, path = sys.argv[1], sys.argv[2]
s = json.load(open(path))
if len(sys.argv) > 3: s = s[sys.argv[3]]
ok = s["successes"] > 0
f = lambda m, d, k: f"{s[m]:.{k}f} ± {s[d]:.{k}f}" if ok else "—"
print(f"| {label} | {s['trials']} | {100 * s['success_rate']:.1f} | {f('ts_mean', 'ts_std', 1)} | "
      f"{f('re_mean_rad', 're_std_rad', 4)} | {f('te_mean_cm', 'te_std_cm', 3)} | {s['inference_us_mean']:.2f} |")
PY
}
header='| Controller · objects | Episodes | SR (%) | TS (0.1 s) | RE (rad) | TE (cm) | Inference (µs) |
| --- | --- | --- | --- | --- | --- | --- |'
case $what in
  unseen)
    model=$1 out=$2
    mkdir -p "$out"
    for controller in ohpn pbvs-centroid-scaled; do
      flags=()
      [[ $controller == ohpn ]] && flags=(--model "$model")
      "$bin" eval --object procedural --objects 200 --object-seed 1003000 --trials 5 --seed 1003 \
        --controller "$controller" "${flags[@]}" --jobs 2 --progress none --out "$out/$controller" >/dev/null
    done
    {
      echo "# 200 unseen procedural objects (1003000-1003199), 5 episodes each, seed 1003"
      echo
      echo "$header"
      for controller in ohpn pbvs-centroid-scaled; do
        for family in all on_table raised; do
          row "$controller · $family" "$out/$controller/summary.json" "$family"
        done
      done
    } > "$out/table.md"
    ;;
  paper)
    model=$1 out=$2
    mkdir -p "$out"
    {
      echo "# The paper's objects, 500 episodes each, seed 1004"
      echo
      echo "$header"
      for object in apriltag charging_port toy_horse; do
        "$bin" eval --object "$object" --trials 500 --seed 1004 --controller ohpn --model "$model" \
          --jobs 2 --progress none --out "$out/$object/ohpn" >/dev/null
        "$bin" eval --object "$object" --trials 500 --seed 1004 --controller hpn \
          --model "resources/models/${object}_hpn.hsm" --jobs 2 --progress none --out "$out/$object/hpn" >/dev/null
        row "ohpn (any object) · $object" "$out/$object/ohpn/summary.json"
        row "hpn (${object}_hpn.hsm) · $object" "$out/$object/hpn/summary.json"
      done
    } > "$out/table.md"
    ;;
  finetune)
    model=$1 object=$2 out=$3
    mkdir -p "$out"
    # A short schedule, with the learner acting from the start (β0 = 0; the teacher labels): the
    # any-object model already servoes the object. Chosen on development seed 2 (bench/SEEDS.md).
    "$bin" train controller --arch ohpn --object "$object" --init "$model" --beta0 0 --epochs 3 --steps-per-epoch 10000 \
      --batches 100 --lr 1e-4 --failure-steps 5000 --eval-every 1 --eval-trials 100 --threads 2 \
      --progress none --out "$out/train" >/dev/null
    "$bin" eval --object "$object" --trials 500 --seed 1004 --controller ohpn --model "$out/train/best.hsm" \
      --jobs 2 --progress none --out "$out/bench" >/dev/null
    wall=$(python3 -c "import json; print(round(json.load(open('$out/train/metrics.json'))['wall_seconds'], 1))")
    {
      echo "# $object: fine-tuned from $model in $wall s (the best validated epoch), 500 episodes, seed 1004"
      echo
      echo "$header"
      row "ohpn fine-tuned · $object" "$out/bench/summary.json"
    } > "$out/table.md"
    ;;
  *)
    echo "usage: bench/any_object.sh unseen|paper|finetune ..." >&2
    exit 2
    ;;
esac
cat "$out/table.md"
