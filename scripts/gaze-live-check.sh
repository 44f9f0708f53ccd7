#!/usr/bin/env bash
# The live check of docs/gaze.md: remote_server on a sequence, user_client replaying a Vive
# trace with and without gaze prediction; prints the gaze error, foveal hit rate and bytes per
# frame from the client's stats.
# (and with the saccade method plus a constant fovea margin, default 2°).
#   scripts/gaze-live-check.sh [trace.csv] [source] [condition] [frames] [margin-deg]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
data=../shared
trace="${1:-$data/gaze/htc_vive_pro_eye/TESTNA01_360VR_Fist3.csv}"
source="${2:-icl:$data/datasets/icl_nuim_livingroom1}"
condition="${3:-F2}"
frames="${4:-360}"
server=build/remote_server/remote_server
client=build/user_client/user_client
[ -x "$server" ] && [ -x "$client" ] || { echo "build first: bash scripts/build-and-test.sh" >&2; exit 1; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
printf '| prediction | frames | e2e median ms | gaze-to-photon median ms | gaze error mean / p95 ° | foveal hit rate (unwidened) | visible misses / frames | bytes / frame median (mean) |\n|---|---|---|---|---|---|---|---|\n'
margin="${5:-2}"
for run in none saccade "saccade+$margin"; do
  predict="${run%%+*}"
  m=0
  [ "$run" != "$predict" ] && m="${run#*+}"
  rm -f "$work/port"
  "$server" --source "$source" --port 0 --port-file "$work/port" --max-clients 1 > "$work/server.log" 2>&1 &
  pid=$!
  for _ in $(seq 100); do [ -s "$work/port" ] && break; sleep 0.1; done
  "$client" --connect "127.0.0.1:$(cat "$work/port")" --condition "$condition" --gaze "vive:$trace" \
    --gaze-predict "$predict" --fovea-margin-deg "$m" --no-render --frames "$frames" --stats-json "$work/$run.json" \
    > "$work/client.log" 2>&1 || { echo "client failed:"; cat "$work/client.log"; }
  kill "$pid" 2> /dev/null || true
  wait "$pid" 2> /dev/null || true
  /usr/bin/python3 - "$work/$run.json" "$run" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"| {sys.argv[2]} | {s['frames_rendered']} | {s['e2e_ms']['median']:.1f} | {s['gaze_to_photon_ms']['median']:.1f} "
      f"| {s['gaze_error_deg']['mean']:.2f} / {s['gaze_error_deg']['p95']:.2f} "
      f"| {s['foveal_hit_rate']:.3f} ({s['foveal_hit_rate_unwidened']:.3f}) "
      f"| {s.get('visible_misses', 0)} / {s.get('visible_frames', 0)} "
      f"| {s['bytes_per_frame']['median']:.0f} ({s['bytes_per_frame']['mean']:.0f}) |")
PY
done
