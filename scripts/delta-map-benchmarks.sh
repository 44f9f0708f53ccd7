#!/usr/bin/env bash
# The delta map tables of docs/delta_streaming.md: remote_server in map mode (ground-truth
# poses) on every sequence available, the sequence once and then its last frame held (a camera
# that stopped), one user_client per map stream (delta, full) with a scanpath gaze; bytes per
# frame while the map grows (by thirds of the sequence) and once it is built, and a plot.
#   scripts/delta-map-benchmarks.sh [out-dir] [condition] [held-frames]
#   (defaults out/delta_map, F1, 150; about a minute per sequence)
#   SERVER_ARGS="--block-grid zero" adds remote_server options to every run.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
out="${1:-out/delta_map}"
condition="${2:-F1}"
held="${3:-150}"
server=build/remote_server/remote_server
client=build/user_client/user_client
[ -x "$server" ] && [ -x "$client" ] || { echo "build first: bash scripts/build-and-test.sh" >&2; exit 1; }
data=../shared/datasets
sources=("synthetic?frames=300")
[ -d "$data/icl_nuim_livingroom1" ] && sources=("icl:$data/icl_nuim_livingroom1" "${sources[@]}")
[ -d "$data/7scenes_redkitchen" ] && sources+=("7scenes:$data/7scenes_redkitchen")
mkdir -p "$out"
summary="$out/summary.md"
{
  echo "| sequence | map stream | frames | bytes/frame, growing: 1st / 2nd / 3rd third | last / middle third | map growth, surfels/frame by third | bytes per new surfel, 2nd / 3rd third | bytes/frame, built (held) | built vs full | e2e median ms | points held (full: per frame) |"
  echo "|---|---|---|---|---|---|---|---|---|---|---|"
} > "$summary"
for source in "${sources[@]}"; do
  name="$(basename "${source#*:}")"
  name="${name%%\?*}"
  # full and delta with the condition; FREF full gives the whole map's size per frame.
  for stream in full delta mapsize; do
    run="$out/${name}_${stream}"
    cond="$condition" ms="$stream"
    [ "$stream" = mapsize ] && cond=FREF ms=full
    rm -f "$run.port"
    # shellcheck disable=SC2086  # SERVER_ARGS is a list of options
    "$server" --source "$source" --mode map --pose gt --map-stream "$ms" --no-loop ${SERVER_ARGS:-} \
      --hold-last "$held" --port 0 --port-file "$run.port" --max-clients 1 > "$run.server.log" 2>&1 &
    pid=$!
    for _ in $(seq 100); do [ -s "$run.port" ] && break; sleep 0.1; done
    "$client" --connect "127.0.0.1:$(cat "$run.port")" --condition "$cond" --gaze scanpath:3 \
      --no-render --frames 100000 --stats-json "$run.json" > "$run.client.log" 2>&1 \
      || { echo "client failed ($source, $stream):"; tail -3 "$run.client.log"; }
    kill "$pid" 2> /dev/null || true
    wait "$pid" 2> /dev/null || true
  done
  /usr/bin/python3 - "$out" "$name" "$held" >> "$summary" <<'PY'
import json, sys, statistics as st
out, name, held = sys.argv[1], sys.argv[2], int(sys.argv[3])
runs = {m: json.load(open(f"{out}/{name}_{m}.json")) for m in ("full", "delta")}
def phases(frames):
    last_id = max(f["frame_id"] for f in frames)
    grow = [f for f in frames if f["frame_id"] <= last_id - held]
    built = [f for f in frames if f["frame_id"] > last_id - held + 30]  # 1 s after the stop
    n = len(grow)
    thirds = [grow[i * n // 3:(i + 1) * n // 3] for i in range(3)]
    mean = lambda fs: st.fmean(f["bytes"] for f in fs) if fs else float("nan")
    return [mean(t) for t in thirds], mean(built)
full_thirds, full_built = phases(runs["full"]["frames"])
# The whole map's size per frame (FREF streams every stable surfel): its growth by third.
size = json.load(open(f"{out}/{name}_mapsize.json"))["frames"]
last_id = max(f["frame_id"] for f in size)
grow = [f for f in size if f["frame_id"] <= last_id - held]
n = len(grow)
growth = []
for i in range(3):
    a, b = grow[i * n // 3], grow[max(i * n // 3, (i + 1) * n // 3 - 1)]
    growth.append((b["points"] - a["points"]) / max(1, b["frame_id"] - a["frame_id"]))
for m in ("full", "delta"):
    s = runs[m]
    thirds, built = phases(s["frames"])
    held_pts = s["map_points"]["median"] if m == "delta" else s["points_per_frame"]["median"]
    per_new = lambda b, g: f"{b / g:.1f}" if g > 0 else "–"
    print(f"| {name} | {m} | {s['frames_rendered']} | {thirds[0]:.0f} / {thirds[1]:.0f} / {thirds[2]:.0f} "
          f"| {thirds[2] / thirds[1]:.2f} | {growth[0]:.0f} / {growth[1]:.0f} / {growth[2]:.0f} "
          f"| {per_new(thirds[1], growth[1])} / {per_new(thirds[2], growth[2])} "
          f"| {built:.0f} | {100 * built / full_built:.1f} % "
          f"| {s['e2e_ms']['median']:.1f} | {held_pts:.0f} |")
# bytes per frame over time, both streams
with open(f"{out}/{name}_bytes.csv", "w") as f:
    f.write("frame,full_bytes,delta_bytes,delta_map_points,full_points\n")
    d = {x["frame_id"]: x for x in runs["delta"]["frames"]}
    for x in runs["full"]["frames"]:
        y = d.get(x["frame_id"])
        if y: f.write(f"{x['frame_id']},{x['bytes']},{y['bytes']},{y['map_points']},{x['points']}\n")
PY
  if command -v gnuplot > /dev/null; then
    gnuplot <<GP || true
set terminal pngcairo noenhanced size 1200,450
set output '$out/${name}_bytes.png'
set datafile separator ','
set key top right
set xlabel 'frame'
set ylabel 'payload bytes per frame'
set title '$name, $condition: full map stream vs delta (sequence, then the camera held for $held frames)'
plot '$out/${name}_bytes.csv' using 1:2 with lines lw 1.5 title 'full', '' using 1:3 with lines lw 1.5 title 'delta'
GP
  fi
done
cat "$summary"
