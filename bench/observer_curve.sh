#!/usr/bin/env bash
# The paper's annotation curve (Table V's observers): one neural observer per
# number of annotations n (80 % train, 20 % validation, by the file's split),
# each trained for about the same number of batches (BATCHES, 4500), then
# scored on held-out lab and unseen renders. THREADS sets torch's threads,
# STRIDE the heatmap stride (4, the default, or 8), PHOTOS a folder of photographs for
# background replacement (for example /usr/share/wallpapers), PRETRAINED an
# observer file whose weights every point starts from (for example one trained
# on another object's renders, the paper's pretrained ResNet-18 in our terms),
# TURNS the share of augmented images turned by up to 180 degrees (--augment-turns),
# OBJECT the object (default apriltag),
# AUGMENT_BY the share of the epochs after which augmentation starts at the latest (--augment-by).
#   bench/observer_curve.sh DATASET_DIR HELD_LAB_DIR HELD_UNSEEN_DIR OUT_DIR [N...] [HYPERSERVO]
# DATASET_DIR from `hyperservo render --object apriltag --count 750 --scene lab --seed 11 --out DIR`,
# the held-out sets from `render --count 300 --scene lab --seed 99` and `--scene unseen --seed 98`.
set -euo pipefail
data=$1 held=$2 unseen=$3 out=$4
shift 4
counts=(${COUNTS:-600 300 100 60 30})
bin=${HYPERSERVO:-build/app/hyperservo}
object=${OBJECT:-apriltag}  # the object file or built-in name the data set was rendered with
batches=${BATCHES:-4500}   # 60 epochs of the 600-annotation set
threads=${THREADS:-0}      # 0: every core
extra=(--stride "${STRIDE:-4}")
[ -n "${PHOTOS:-}" ] && extra+=(--background-photos "$PHOTOS")
[ -n "${PRETRAINED:-}" ] && extra+=(--pretrained "$PRETRAINED")
[ -n "${TURNS:-}" ] && extra+=(--augment-turns "$TURNS")
[ -n "${AUGMENT_BY:-}" ] && extra+=(--augment-by "$AUGMENT_BY")
mkdir -p "$out"
echo "| annotations | train images | epochs | wall (s) | validation error (px) | held-out lab: found, mean px | held-out unseen: found, mean px |" > "$out/curve.md"
echo "| --- | --- | --- | --- | --- | --- | --- |" >> "$out/curve.md"
for n in "${counts[@]}"; do
  train=$(( n * 8 / 10 ))
  per_epoch=$(( (train + 7) / 8 ))
  epochs=$(( (batches + per_epoch - 1) / per_epoch ))
  every=$(( epochs / 60 > 1 ? epochs / 60 : 1 ))
  run="$out/n$n"
  "$bin" train observer --dataset "$data/annotations.json" --object "$object" --count "$n" --epochs "$epochs" \
      --validate-every "$every" --threads "$threads" "${extra[@]}" --out "$run" --progress none > "$run.train.json"
  "$bin" detect --observer neural --model "$run/best.hsm" --object "$object" --dataset "$held/annotations.json" --json > "$run.lab.json"
  "$bin" detect --observer neural --model "$run/best.hsm" --object "$object" --dataset "$unseen/annotations.json" --json > "$run.unseen.json"
  python3 - "$n" "$run" "$epochs" >> "$out/curve.md" <<'PY'
import json, sys
n, run, epochs = sys.argv[1], sys.argv[2], sys.argv[3]
m = json.load(open(run + "/metrics.json")); c = json.load(open(run + "/config.json"))
lab = json.load(open(run + ".lab.json")); un = json.load(open(run + ".unseen.json"))
wall = json.loads(open(run + "/log.jsonl").read().splitlines()[-1])["wall_s"]
print(f"| {n} | {c['train_images']} | {epochs} | {wall:.0f} | {m['validation_error_px']:.2f} | "
      f"{lab['found']}/{lab['images']}, {lab['mean_error_px']:.2f} | {un['found']}/{un['images']}, {un['mean_error_px']:.2f} |")
PY
done
cat "$out/curve.md"
