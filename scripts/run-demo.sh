#!/usr/bin/env bash
# The main job end to end on the embedded synthetic scene (no external data):
# builds, starts remote_server on a free loopback port, streams to an off-screen user_client
# with a synthetic scanpath gaze, once foveated (F2) and once full (FREF), saves rendered PNGs
# and prints the latency / bandwidth summary of both; then measures what the client drew against
# the truth from the demo's viewpoint (fr_render_eval: cracks and foveal SSIM of F2 and FREF).
#   scripts/run-demo.sh [source-uri]      default: synthetic
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/install-deps.sh
export CCACHE_BASEDIR="$root"
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo > /dev/null
cmake --build build -j "$(nproc)" --target remote_server user_client fr_render_eval

source_uri="${1:-synthetic}"
out="$root/out/demo"
rm -rf "$out" && mkdir -p "$out"
./build/remote_server/remote_server --source "$source_uri" --port 0 --port-file "$out/port" \
  2> "$out/server.log" &
server=$!
trap 'kill $server 2>/dev/null || true' EXIT
for _ in $(seq 1 200); do [ -s "$out/port" ] && break; sleep 0.05; done
[ -s "$out/port" ] || { echo "remote_server did not start:"; cat "$out/server.log"; exit 1; }
port="$(cat "$out/port")"

run() {  # condition frames
  echo "== $1: streaming $2 frames of $source_uri from 127.0.0.1:$port"
  ./build/user_client/user_client --connect "127.0.0.1:$port" --condition "$1" --offscreen \
    --gaze scanpath:7 --frames "$2" --save-frames "$out/$1" --save-every 10 \
    --stats-json "$out/$1.json"
}
run F2 90
run FREF 45
kill $server 2>/dev/null || true
wait $server 2>/dev/null || true

# What the client draws against the truth (docs/rendering.md): frames 30 and 70 of the source,
# seen as the demo sees them (the head at the source's first pose, 1440 x 1600), F2 and FREF.
for frame in 30 70; do
  ./build/bench/fr_render_eval --source "$source_uri" --frame "$frame" --poses first \
    --conditions F2 --width 1440 --height 1600 --repeats 3 --log-level warn \
    --save "$out/truth_$frame" --json "$out/render_$frame.json" > /dev/null
done

python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
f2, ref = (json.load(open(f"{out}/{c}.json")) for c in ("F2", "FREF"))
print("\n== summary (medians; this machine, one run)")
print(f"{'':24}{'F2':>12}{'FREF':>12}")
for label, key in (("end to end (ms)", "e2e_ms"), ("capture to photon (ms)", "capture_to_photon_ms"),
                   ("points sent / frame", "points_per_frame"),
                   ("points shown", "map_points")):
    if key in f2 and key in ref:  # points shown: the client's block map (raw blocks, the default)
        print(f"{label:24}{f2[key]['median']:12.1f}{ref[key]['median']:12.1f}")
print(f"{'received (MB/s)':24}{f2['rx_bytes_per_s']/1e6:12.3f}{ref['rx_bytes_per_s']/1e6:12.3f}")
print(f"{'bytes / frame (kB)':24}{f2['bytes_per_frame']['median']/1e3:12.1f}{ref['bytes_per_frame']['median']/1e3:12.1f}")
print(f"{'frames rendered':24}{f2['frames_rendered']:12d}{ref['frames_rendered']:12d}")
print(f"{'frames dropped':24}{f2['frames_dropped']:12d}{ref['frames_dropped']:12d}")
print(f"F2 end-to-end latency is {ref['e2e_ms']['median']/max(f2['e2e_ms']['median'],1e-9):.1f}x lower; "
      f"bytes per frame {100*f2['bytes_per_frame']['median']/max(ref['bytes_per_frame']['median'],1):.0f} % of FREF")
print("\n== against the truth (fr_render_eval: what the eye would see of the scene, frames 30 and 70)")
print(f"{'':24}{'F2':>12}{'FREF':>12}")
rows = {}
for frame in (30, 70):
    for r in json.load(open(f"{out}/render_{frame}.json"))["rows"]:
        b = {x["band"]: x for x in r["bands"]}
        rows.setdefault(r["condition"], []).append(b)
for label, band, key, scale in (("cracks, fovea (%)", "fovea", "crack_fraction", 100),
                                ("cracks, whole view (%)", "view", "crack_fraction", 100),
                                ("SSIM, fovea", "fovea", "ssim", 1)):
    vals = [max(b[band][key] for b in rows[c]) if key == "crack_fraction" else
            min(b[band][key] for b in rows[c]) for c in ("F2", "FREF")]
    print(f"{label:24}" + "".join(f"{scale * v:12.3f}" for v in vals))
print("(worst of the two frames; cracks: pixels the truth covers that show background or a surface behind)")
print(f"rendered frames: {out}/F2/*.png, {out}/FREF/*.png; statistics: {out}/F2.json, {out}/FREF.json")
print(f"truth and renders of frames 30 and 70: {out}/truth_30/, {out}/truth_70/")
PY
