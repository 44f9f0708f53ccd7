#!/usr/bin/env bash
# The gaze tables of docs/gaze.md: fr_gaze_eval on every Vive recording under a folder (and the
# synthetic scanpath) at 50 and 100 ms, a JSON and plot per run, and four summary tables: the
# methods without a fovea margin; with one (what no causal predictor can beat beside it); the
# visible misses (frames outside saccadic suppression and blinks) against the bound; and each
# recording with one eye lost throughout and a third of the other's samples lost, beside it.
#   scripts/gaze-benchmarks.sh [trace-dir] [out-dir] [margin-deg]
#   (defaults ../shared/gaze, out/gaze, 2)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
dir="${1:-../shared/gaze}"
out="${2:-out/gaze}"
margin="${3:-2}"
eval_bin=build/bench/fr_gaze_eval
[ -x "$eval_bin" ] || { echo "build first: bash scripts/build-and-test.sh" >&2; exit 1; }
mkdir -p "$out"
specs=()
while IFS= read -r f; do specs+=("vive:$f"); done < <(find "$dir" -name '*.csv' | sort)
specs+=("scanpath:1")
summary="$out/summary.md"
margin_summary="$out/summary_margin.md"
{
  echo "| trace | latency ms | misses none | misses saccade | misses saccade + ${margin}° margin | foresight bound, ${margin}° margin | miss cut, saccade + margin | post-saccade error none → saccade + margin ° | hit rate none → saccade + margin |"
  echo "|---|---|---|---|---|---|---|---|---|"
} > "$margin_summary"
{
  echo "| trace | latency ms | saccades/s | misses none → saccade (unforeseeable) | miss cut | foreseeable cut | post-saccade error none → saccade ° | hit rate none → saccade | fovea area × |"
  echo "|---|---|---|---|---|---|---|---|---|"
} > "$summary"
visible_summary="$out/summary_visible.md"
masked_summary="$out/summary_masked.md"
{
  echo "| trace | latency ms | visible frames | visible misses none | saccade | saccade + ${margin}° | foresight bound | bound, ${margin}° | bound, one sample to detect, ${margin}° | misses (all frames) none → saccade + ${margin}° |"
  echo "|---|---|---|---|---|---|---|---|---|---|"
} > "$visible_summary"
{
  echo "| trace | latency ms | eye lost | rows lost of the other eye | hit rate none: binocular → masked | saccade: binocular → masked | fovea area × saccade: binocular → masked |"
  echo "|---|---|---|---|---|---|---|"
} > "$masked_summary"
for spec in "${specs[@]}"; do
  case "$spec" in
    vive:* | csv:*) name="$(basename "${spec#*:}" .csv)" ;;
    *) name="${spec//:/_}" ;;
  esac
  for latency in 50 100; do
    run="$out/${name}_${latency}ms"
    "$eval_bin" --gaze "$spec" --latency-ms "$latency" --json "$run.json" --out "$run" > "$run.txt"
    /usr/bin/python3 - "$run.json" "$name" "$latency" >> "$summary" <<'PY'
import json, sys
j = json.load(open(sys.argv[1])); m = j["methods"]; n, s = m["none"], m["saccade"]
fn, fs = n["misses"] - n["unforeseeable_misses"], s["misses"] - s["unforeseeable_misses"]
cut = lambda a, b: f"{100 * (a - b) / a:.0f} %" if a else "–"
print(f"| {sys.argv[2]} | {sys.argv[3]} | {j['trace_summary']['saccades_per_s']:.1f} "
      f"| {n['misses']} ({n['unforeseeable_misses']}) → {s['misses']} ({s['unforeseeable_misses']}) "
      f"| {cut(n['misses'], s['misses'])} | {cut(fn, fs)} "
      f"| {n['post_saccade_error_deg']['mean']:.2f} → {s['post_saccade_error_deg']['mean']:.2f} "
      f"| {n['foveal_hit_rate']:.3f} → {s['foveal_hit_rate']:.3f} | {s['fovea_area_factor']:.2f} |")
PY
    "$eval_bin" --gaze "$spec" --latency-ms "$latency" --fovea-margin-deg "$margin" \
      --json "${run}_margin.json" > "${run}_margin.txt"
    /usr/bin/python3 - "$run.json" "${run}_margin.json" "$name" "$latency" >> "$margin_summary" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
n, s, sm = a["methods"]["none"], a["methods"]["saccade"], b["methods"]["saccade"]
cut = lambda x, y: f"{100 * (x - y) / x:.0f} %" if x else "–"
print(f"| {sys.argv[3]} | {sys.argv[4]} | {n['misses']} | {s['misses']} | {sm['misses']} "
      f"| {b['foresight_bound']['misses']} | {cut(n['misses'], sm['misses'])} "
      f"| {n['post_saccade_error_deg']['mean']:.2f} → {sm['post_saccade_error_deg']['mean']:.2f} "
      f"| {n['foveal_hit_rate']:.3f} → {sm['foveal_hit_rate']:.3f} |")
PY
    /usr/bin/python3 - "$run.json" "${run}_margin.json" "$name" "$latency" >> "$visible_summary" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
n, s, sm = a["methods"]["none"], a["methods"]["saccade"], b["methods"]["saccade"]
bound, bound_m = a["foresight_bound"]["visible_misses"], b["foresight_bound"]["visible_misses"]
detect_m = b["detection_bound"]["visible_misses"]
print(f"| {sys.argv[3]} | {sys.argv[4]} | {n['visible_frames']} | {n['visible_misses']} "
      f"| {s['visible_misses']} | {sm['visible_misses']} | {bound} | {bound_m} | {detect_m} "
      f"| {n['misses']} → {sm['misses']} |")
PY
    if [[ "$spec" == vive:* ]]; then
      for eye in right left; do
        "$eval_bin" --gaze "$spec" --latency-ms "$latency" --methods none,saccade --mask-eye "$eye" \
          --write-masked "${run}_masked_${eye}.csv" --json "${run}_masked_${eye}.json" \
          > "${run}_masked_${eye}.txt"
        /usr/bin/python3 - "$run.json" "${run}_masked_${eye}.json" "$name" "$latency" "$eye" \
          "${run}_masked_${eye}.txt" >> "$masked_summary" <<'PY'
import json, re, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
lost = re.search(r"([0-9]+) % of the other's rows lost", open(sys.argv[6]).read()).group(1)
n0, s0, n1, s1 = a["methods"]["none"], a["methods"]["saccade"], b["methods"]["none"], b["methods"]["saccade"]
print(f"| {sys.argv[3]} | {sys.argv[4]} | {sys.argv[5]} | {lost} % "
      f"| {n0['foveal_hit_rate']:.3f} → {n1['foveal_hit_rate']:.3f} "
      f"| {s0['foveal_hit_rate']:.3f} → {s1['foveal_hit_rate']:.3f} "
      f"| {s0['fovea_area_factor']:.2f} → {s1['fovea_area_factor']:.2f} |")
PY
      done
    fi
  done
done
cat "$summary"
echo
cat "$margin_summary"
echo
cat "$visible_summary"
echo
cat "$masked_summary"
