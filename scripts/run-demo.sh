#!/usr/bin/env bash
# The main job end to end on the embedded synthetic scene (no external data):
# builds, starts remote_server on a free loopback port, streams to an off-screen user_client
# with a synthetic scanpath gaze, once foveated (F2) and once full (FREF), saves rendered PNGs
# and prints the latency / bandwidth summary of both.
#   scripts/run-demo.sh [source-uri]      default: synthetic
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/install-deps.sh
export CCACHE_BASEDIR="$root"
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo > /dev/null
cmake --build build -j "$(nproc)" --target remote_server user_client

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
print(f"rendered frames: {out}/F2/*.png, {out}/FREF/*.png; statistics: {out}/F2.json, {out}/FREF.json")
PY
