#!/usr/bin/env bash
# The tables of docs/rendering.md: every condition drawn by the client's renderer against the
# truth (fr_render_eval) on the synthetic room (exact and through a Kinect's noise), ICL-NUIM and
# 7-Scenes (when ../shared/datasets has them), at 720x800, 1440x1600 and side-by-side stereo
# 1440x1600 per eye, from the camera's pose and from moved ones.
#   scripts/render-benchmarks.sh [out-dir]        default out/render; needs a build in build/
# Writes one JSON per (source, resolution) into the out dir and prints the Markdown tables.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
out="${1:-out/render}"
mkdir -p "$out"
eval_bin=build/bench/fr_render_eval
[ -x "$eval_bin" ] || { echo "build first: cmake --build build --target fr_render_eval" >&2; exit 1; }
data=../shared/datasets
sources=("synthetic 30" "synthetic?noise=kinect 90")
[ -d "$data/icl_nuim_livingroom1" ] && sources+=("icl:$data/icl_nuim_livingroom1 100")
[ -d "$data/7scenes_redkitchen" ] && sources+=("7scenes:$data/7scenes_redkitchen 100")
conditions="${CONDITIONS:-F0,F1,F2,F3,continuous}"
poses="camera,nearer:0.5,offaxis:30,first"
detector=../shared/models/yolo-fastest-1.1-xl
object_args=(--conditions FOV,SEMA_FOV,GEOM_FOV,MERG_FOV)
[ -d "$detector" ] && object_args+=(--detector-model "$detector")
for entry in "${sources[@]}"; do
  set -- $entry
  uri=$1 frame=$2
  name=$(echo "$uri" | sed 's|^\([a-z0-9]*\):.*/|\1_|; s|[?=&]|_|g')
  for res in "720 800" "1440 1600" "2880 1600 --stereo"; do
    set -- $res
    w=$1 h=$2 stereo=${3:-}
    tag="${w}x${h}${stereo:+_stereo}"
    echo "== $uri frame $frame at $tag" >&2
    "$eval_bin" --source "$uri" --frame "$frame" --poses "$poses" --conditions "$conditions" \
      --width "$w" --height "$h" $stereo --repeats "${REPEATS:-5}" --log-level warn \
      --json "$out/${name}_${tag}.json" > /dev/null
    # The object conditions (geometric segments, and COCO detections where the model is there).
    [ -n "${NO_OBJECTS:-}" ] || "$eval_bin" --source "$uri" --frame "$frame" --poses "$poses" \
      "${object_args[@]}" --width "$w" --height "$h" $stereo --repeats 1 --log-level warn \
      --json "$out/${name}_${tag}_objects.json" > /dev/null
  done
done
python3 - "$out" <<'PY'
import glob, json, os, sys
out = sys.argv[1]
rows = {}
for f in sorted(glob.glob(os.path.join(out, "*.json"))):
    j = json.load(open(f))
    res = f"{j['width']}x{j['height']}" + (" stereo" if j.get("stereo") else "")
    for r in j["rows"]:
        if "_objects" in f and r["condition"] == "FREF":
            continue  # the same FREF as the plain run's
        b = {x["band"]: x for x in r["bands"]}
        rows.setdefault((j["source"].split("/")[-1], res), []).append((r["pose"], r["condition"], b))
print("Cracks, % of the truth's pixels (fovea / whole view), worst pose, and SSIM (fovea / view), "
      "worst pose:\n")
print("| sequence | resolution | condition | cracks fovea | cracks view | SSIM fovea | SSIM view |")
# (— : no pixel of that band shows the condition's selection from any pose)
print("|---|---|---|---|---|---|---|")
for (src, res), rs in rows.items():
    for cond in dict.fromkeys(c for _, c, _ in rs):
        bs = [b for _, c, b in rs if c == cond]
        def worst(band, key, pick):
            vals = [b[band][key] for b in bs if b[band]["truth_px"] > 0]
            return pick(vals) if vals else None
        def cell(v, fmt):
            return "—" if v is None else fmt.format(v)
        print(f"| {src} | {res} | {cond} | {cell(worst('fovea', 'crack_fraction', max), '{:.2%}')} "
              f"| {cell(worst('view', 'crack_fraction', max), '{:.2%}')} "
              f"| {cell(worst('fovea', 'ssim', min), '{:.4f}')} | {cell(worst('view', 'ssim', min), '{:.4f}')} |")
PY
