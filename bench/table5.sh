#!/usr/bin/env bash
# Table V from nothing: the rendered data sets, one observer per number of
# annotations (bench/observer_curve.sh), stage 3 from 300 and from 30
# annotations, then bench/paper_tables.sh table5 on the test seed.
#   bench/table5.sh WORK_DIR [CONTROLLER]
# CONTROLLER is the stage-1 HPN-NC that stage 3 starts from (default
# resources/models/OBJECT_hpn.hsm). OBJECT (default charging_port), THREADS
# (default 2), PHOTOS (default /usr/share/wallpapers), COUNTS (default
# "600 300 100 60 30"), E2E_COUNTS (default "300 30"), TRIALS (50) and SEED
# (1001) as in the scripts it calls; a step whose output exists is not rerun.
set -euo pipefail
work=$1
object=${OBJECT:-charging_port}
controller=${2:-resources/models/${object}_hpn.hsm}
bin=${HYPERSERVO:-build/app/hyperservo}
threads=${THREADS:-2}
photos=${PHOTOS:-/usr/share/wallpapers}
here=$(dirname "$0")
[ -d "$photos" ] || { echo "table5: no photo folder $photos (apt-get install plasma-workspace-wallpapers, or set PHOTOS)" >&2; exit 2; }
mkdir -p "$work"
render() {  # dir count scene seed
  [ -f "$1/annotations.json" ] || "$bin" render --object "$object" --count "$2" --scene "$3" --seed "$4" --out "$1" > /dev/null
}
render "$work/data" 750 lab 11
render "$work/held_lab" 300 lab 99
render "$work/held_unseen" 300 unseen 98
missing=()
for n in ${COUNTS:-600 300 100 60 30}; do
  [ -f "$work/curve/n$n/best.hsm" ] || missing+=("$n")
done
if [ ${#missing[@]} -gt 0 ]; then
  OBJECT=$object COUNTS="${missing[*]}" THREADS=$threads PHOTOS=$photos HYPERSERVO=$bin \
    bash "$here/observer_curve.sh" "$work/data" "$work/held_lab" "$work/held_unseen" "$work/curve"
fi
e2e_runs=()
for n in 300 30; do
  if [[ " ${E2E_COUNTS:-300 30} " == *" $n "* ]]; then
    run="$work/e2e$n"
    if [ ! -f "$run/best_controller.hsm" ]; then
      "$bin" train e2e --controller-model "$controller" --observer-model "$work/curve/n$n/best.hsm" \
        --dataset "$work/data/annotations.json" --count "$n" --object "$object" --scene unseen \
        --background-photos "$photos" --motion-label-batch 2 --threads "$threads" --progress none \
        --out "$run" > "$run.train.json"
    fi
    e2e_runs+=("$run")
  else
    e2e_runs+=(-)
  fi
done
OBJECT=$object HYPERSERVO=$bin EVAL_FLAGS="${EVAL_FLAGS:---jobs $threads}" bash "$here/paper_tables.sh" table5 \
  "$work/curve" "${e2e_runs[0]}" "${e2e_runs[1]}" "$work/table5" "${TRIALS:-50}" "${SEED:-1001}"
