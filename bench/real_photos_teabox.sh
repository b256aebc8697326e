#!/usr/bin/env bash
# An observer trained on real photographs: ViSP's teabox sequence (39 frames,
# 640x480, a tea box on a table, the camera moving around it), ground truth
# from ViSP's model-based tracker (edges), eight box corners as keypoints.
# TRAIN frames spread over the sequence train the observer; the others are
# held out and scored.
#   bash bench/real_photos_teabox.sh VISP_SOURCE OUT [TRAIN=20] [BATCHES=600]
# VISP_SOURCE: a checkout of https://github.com/lagadic/visp (its tutorial
# holds the video, the CAO model and the tracker's settings).
# bench/data/teabox_init.json: the first frame's pixels of six corners, found by eye once.
set -euo pipefail
visp=$1 out=$2 train=${3:-20} batches=${4:-600}  # 600: 300 epochs of 20 frames
bin=${HYPERSERVO:-build/app/hyperservo}
truth_bin=${TRUTH:-build/bench/visp_mbt_truth}
model=$visp/tutorial/tracking/model-based/generic/model/teabox
mkdir -p "$out"
MBT_EDGES_ONLY=1 "$truth_bin" "$model/teabox.mp4" "$model/teabox.cao" "$model/teabox.xml" \
  "$(dirname "$0")/data/teabox_init.json" "$out/truth" "$train" > "$out/truth.log"
per_epoch=$(( (train * 8 / 10 + 7) / 8 ))
epochs=$(( (batches + per_epoch - 1) / per_epoch ))
"$bin" train observer --dataset "$out/truth/train.json" --images "$out/truth/images" --object "$out/truth/object.json" \
  --camera "$out/truth/camera.json" --count "$train" --epochs "$epochs" --validate-every $(( epochs / 30 > 1 ? epochs / 30 : 1 )) \
  --stride 4 --background-photos "${PHOTOS:-/usr/share/wallpapers}" --threads "${THREADS:-0}" --progress none \
  --out "$out/observer" > "$out/observer.json"
"$bin" detect --observer neural --model "$out/observer/best.hsm" --object "$out/truth/object.json" \
  --camera "$out/truth/camera.json" --dataset "$out/truth/held_out.json" --json > "$out/held_out_detect.json"
python3 - "$out/held_out_detect.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
print(f"held-out frames: found {r['found']}/{r['images']}, mean error {r['mean_error_px']:.2f} px; per corner: " +
      ", ".join(f"{k['name']} " + ("never visible" if k['mean_error_px'] is None else f"{k['mean_error_px']:.2f}")
                for k in r["keypoints"]) +
      f"; occluded labels the observer also called occluded: {r['occluded_agreed']}/{r['occluded_labels']}"
      f"; visible labels it called occluded: {r['visible_called_occluded']}/{r['visible_labels']}")
PY
