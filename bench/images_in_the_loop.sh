#!/bin/bash
# The neural observer and registration in the loop on unseen scenes (the
# README's headline run), timed for two builds on the same episodes, one
# after the other on this machine: e.g. the build before a speed-up and this
# one. Each run's wall time, frames, frames per second and success rate.
#
#   bash bench/images_in_the_loop.sh OLD_HYPERSERVO [EPISODES (0-49)] [JOBS (3)] [OUT (runs/images-in-the-loop)]
#
# OLD_HYPERSERVO runs without --jobs (builds before it had none); this build
# runs with --jobs JOBS and with --jobs 1.
set -euo pipefail
old=$1 episodes=${2:-0-49} jobs=${3:-3} out=${4:-runs/images-in-the-loop}
new=$(dirname "$0")/../build/app/hyperservo
models=resources/models/e2e_unseen
args=(eval --controller hpn --model "$models/apriltag_hpn.hsm" --observer neural
      --observer-model "$models/apriltag_observer.hsm" --scene unseen --register-desired
      --episodes "$episodes" --seed 1 --progress none)
mkdir -p "$out"
printf '| build | options | wall (s) | frames | frames/s | SR |\n| --- | --- | --- | --- | --- | --- |\n'
run() {
  local label=$1 dir=$2
  shift 2
  "$@" --out "$dir" > "$dir.log" 2>&1
  python3 - "$dir/summary.json" "$label" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
frames = s.get("observed_frames", 0) + s["trials"]  # each episode's frames and its desired image
label, options = sys.argv[2].split("|")
print(f"| {label} | {options} | {s['wall_seconds']:.1f} | {frames} | {frames / s['wall_seconds']:.1f} | "
      f"{100 * s['success_rate']:.1f} % ({s['successes']}/{s['trials']}) |")
PY
}
run "old ($old)|as it runs" "$out/old" "$old" "${args[@]}"
run "this build|--jobs 1" "$out/new_jobs1" "$new" "${args[@]}" --jobs 1
run "this build|--jobs $jobs" "$out/new_jobs$jobs" "$new" "${args[@]}" --jobs "$jobs"
