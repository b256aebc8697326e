#!/usr/bin/env bash
# The paper's real-world tables, regenerated in simulation (unseen scene), one
# command each; Markdown and JSON like `bench`.
#   bench/paper_tables.sh table4 MODELS_DIR OBSERVER E2E_RUN OUT [TRIALS=50] [SEED=1001]
#     every controller with the same neural observer, plus HPN-NC & E2E (E2E_RUN's
#     best_controller.hsm and best_observer.hsm)
#   bench/paper_tables.sh table5 CURVE_DIR E2E_RUN_300 E2E_RUN_30 OUT [TRIALS=50] [SEED=1001]
#     PBVS-PnP with the observers of bench/observer_curve.sh (CURVE_DIR/nN/best.hsm),
#     and HPN-NC & E2E from 300 and 30 annotations; missing curve points are left
#     out, and "-" for an E2E run leaves its row out
#   bench/paper_tables.sh before-after CONTROLLER OBSERVER E2E_RUN OUT [TRIALS=50] [SEED=1001]
#     one object's HPN-NC before and after E2E (Table VI with the toy horse)
# Every row runs `--protocol ${PROTOCOL:-paper-real}` (docs/protocols.md) in the
# unseen scene, on test seed 1001 unless SEED is given (bench/SEEDS.md).
# OBJECT (default apriltag) names the object and MODELS_DIR's files
# (OBJECT_fcn.hsm, ...); a missing model leaves its row out. LONG=N (table4)
# runs the PBVS-PnP and HPN-NC & E2E rows on N episodes too, as *_long rows.
# HELD=DIR (a labelled set in the unseen scene, from `render --scene unseen`)
# adds observer.md/.json to table4 and before-after: the per-keypoint error of
# the observer before and after E2E on it. EVAL_FLAGS (for example
# --register-desired) is passed to every row's eval.
set -euo pipefail
bin=${HYPERSERVO:-build/app/hyperservo}
what=$1
shift
row() {  # name out_dir -> one Markdown row and one JSON object from summary.json
  python3 - "$1" "$2" <<'PY'
import json, sys
name, out = sys.argv[1], sys.argv[2]
s = json.load(open(out + "/summary.json"))
s["row"] = name
print(json.dumps(s))
PY
}
table() {  # out rows.jsonl -> table.md, table.json
  python3 - "$1" <<'PY'
import json, sys
out = sys.argv[1]
rows = [json.loads(l) for l in open(out + "/rows.jsonl")]
with open(out + "/table.json", "w") as f: json.dump(rows, f, indent=2)
with open(out + "/table.md", "w") as f:
    f.write("| method | SR (%) | TS | RE (rad) | TE (cm) | observer | scene |\n| --- | --- | --- | --- | --- | --- | --- |\n")
    def pm(r, key, digits):  # mean ± std, or a dash where no episode succeeded
        mean, std = r[key + "_mean" + key_unit[key]], r[key + "_std" + key_unit[key]]
        return "—" if mean is None else f"{mean:.{digits}f} ± {std:.{digits}f}"
    key_unit = {"ts": "", "re": "_rad", "te": "_cm"}
    for r in rows:
        f.write(f"| {r['row']} | {100*r['success_rate']:.1f} | {pm(r, 'ts', 1)} | {pm(r, 're', 4)} | {pm(r, 'te', 3)} | "
                f"{r.get('observer','')} | {r.get('scene','')} |\n")
print(open(out + "/table.md").read())
PY
}
observer_table() {  # out before_model after_model -> observer.md, observer.json (when HELD is set)
  [ -n "${HELD:-}" ] || return 0
  for which in before after; do
    local model=$2; [ "$which" = after ] && model=$3
    "$bin" detect --observer neural --model "$model" --object "${OBJECT:-apriltag}" --dataset "$HELD/annotations.json" \
        --json > "$1/observer_$which.json"
  done
  python3 - "$1" <<'PY'
import json, sys
out = sys.argv[1]
rows = {w: json.load(open(f"{out}/observer_{w}.json")) for w in ("before", "after")}
with open(out + "/observer.json", "w") as f: json.dump(rows, f, indent=2)
names = rows["before"]["keypoints"]
with open(out + "/observer.md", "w") as f:
    f.write("| observer | found | mean error (px) | " + " | ".join(k["name"] for k in names) + " |\n")
    f.write("| --- | --- | --- | " + " | ".join("---" for _ in names) + " |\n")
    for w, r in rows.items():
        f.write(f"| {w} E2E | {r['found']}/{r['images']} | {r['mean_error_px']:.2f} | "
                + " | ".join("—" if k['mean_error_px'] is None else f"{k['mean_error_px']:.2f}" for k in r["keypoints"]) + " |\n")
print(open(out + "/observer.md").read())
PY
  # The paper's Fig. 15: the error per keypoint before and after E2E, as a chart.
  local chart=${CHART:-$(dirname "$0")/../build/bench/observer_error_chart}
  if [ -x "$chart" ]; then
    "$chart" "$1/observer.png" "before E2E=$1/observer_before.json" "after E2E=$1/observer_after.json"
  fi
}
eval_row() {  # name out controller model observer observer_model trials seed
  if [ -n "$4" ] && [ ! -f "$4" ]; then echo "no $4: row \"$1\" left out" >&2; return 0; fi
  local images=(--observer-model "$6" --scene unseen ${EVAL_FLAGS:-})  # gt: the true keypoints, no images
  [ "$5" = gt ] && images=()
  "$bin" eval --object "${OBJECT:-apriltag}" --controller "$3" ${4:+--model "$4"} --observer "$5" "${images[@]}" \
      --protocol "${PROTOCOL:-paper-real}" --trials "$7" --seed "$8" --progress none --out "$2" > /dev/null
  row "$1" "$2" >> "$OUT/rows.jsonl"
}
case "$what" in
  table4)
    models=$1 observer=$2 e2e=$3 OUT=$4 trials=${5:-50} seed=${6:-1001}
    mkdir -p "$OUT"; : > "$OUT/rows.jsonl"
    eval_row "PBVS (true pose and keypoints)" "$OUT/pbvs" pbvs "" gt "" "$trials" "$seed"
    eval_row "IBVS (mean depth)" "$OUT/ibvs" ibvs-mean "" neural "$observer" "$trials" "$seed"
    for arch in fcn densenet ae hpn; do
      eval_row "$arch-NC" "$OUT/$arch" "$arch" "$models/${OBJECT:-apriltag}_$arch.hsm" neural "$observer" "$trials" "$seed"
    done
    eval_row "PBVS-PnP" "$OUT/pbvs-pnp" pbvs-pnp "" neural "$observer" "$trials" "$seed"
    eval_row "HPN-NC & E2E" "$OUT/hpn-e2e" hpn "$e2e/best_controller.hsm" neural "$e2e/best_observer.hsm" "$trials" "$seed"
    if [ -n "${LONG:-}" ]; then
      eval_row "PBVS-PnP ($LONG episodes)" "$OUT/pbvs-pnp_long" pbvs-pnp "" neural "$observer" "$LONG" "$seed"
      eval_row "HPN-NC & E2E ($LONG episodes)" "$OUT/hpn-e2e_long" hpn "$e2e/best_controller.hsm" neural "$e2e/best_observer.hsm" "$LONG" "$seed"
    fi
    table "$OUT"; observer_table "$OUT" "$observer" "$e2e/best_observer.hsm" ;;
  table5)
    curve=$1 e2e300=$2 e2e30=$3 OUT=$4 trials=${5:-50} seed=${6:-1001}
    mkdir -p "$OUT"; : > "$OUT/rows.jsonl"
    for n in 600 300 100 60 30; do  # the curve's points that were trained
      [ -f "$curve/n$n/best.hsm" ] || { echo "table5: no $curve/n$n/best.hsm, row left out" >&2; continue; }
      eval_row "PBVS-PnP, observer from $n" "$OUT/pnp$n" pbvs-pnp "" neural "$curve/n$n/best.hsm" "$trials" "$seed"
    done
    for pair in "300 $e2e300" "30 $e2e30"; do  # "-" for a run not made
      set -- $pair
      [ "$2" = - ] && { echo "table5: no E2E run from $1 annotations, row left out" >&2; continue; }
      eval_row "HPN-NC & E2E, observer from $1" "$OUT/e2e$1" hpn "$2/best_controller.hsm" neural "$2/best_observer.hsm" "$trials" "$seed"
    done
    table "$OUT" ;;
  before-after)
    controller=$1 observer=$2 e2e=$3 OUT=$4 trials=${5:-50} seed=${6:-1001}
    mkdir -p "$OUT"; : > "$OUT/rows.jsonl"
    eval_row "HPN-NC before E2E" "$OUT/before" hpn "$controller" neural "$observer" "$trials" "$seed"
    eval_row "HPN-NC & E2E" "$OUT/after" hpn "$e2e/best_controller.hsm" neural "$e2e/best_observer.hsm" "$trials" "$seed"
    table "$OUT"; observer_table "$OUT" "$observer" "$e2e/best_observer.hsm" ;;
  *) echo "usage: $0 table4|table5|before-after ..." >&2; exit 2 ;;
esac
