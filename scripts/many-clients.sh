#!/usr/bin/env bash
# Many viewers of one server: N concurrent user_client processes (--no-render, distinct scanpath
# seeds) against remote_server in raw mode (per-client regions by default), for N in the list; per N
# the median over clients of their frame rate and e2e median, and their dropped frames
# (docs/delta_streaming.md §5).
#   scripts/many-clients.sh [source] [condition] [frames] [N...]
#   (defaults: ICL-NUIM living room 1 if present else synthetic, F2, 300, 1 2 4 8)
#   SERVER_ARGS adds server options: "--raw-stream blocks" (shared blocks, encoded once for every
#   client), "--mode map --pose gt" (map mode; with --map-stream full the whole map every frame).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
data=../shared/datasets
default_source=synthetic
[ -d "$data/icl_nuim_livingroom1" ] && default_source="icl:$data/icl_nuim_livingroom1"
source="${1:-$default_source}"
condition="${2:-F2}"
frames="${3:-300}"
shift $(( $# < 3 ? $# : 3 ))
counts=("$@")
[ ${#counts[@]} -gt 0 ] || counts=(1 2 4 8)
server=build/remote_server/remote_server
client=build/user_client/user_client
[ -x "$server" ] && [ -x "$client" ] || { echo "build first: bash scripts/build-and-test.sh" >&2; exit 1; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
echo "| clients | frames/s per client (median, min) | e2e median ms (median over clients, max) | dropped per client (median) |"
echo "|---|---|---|---|"
for n in "${counts[@]}"; do
  rm -f "$work/port" "$work"/c*.json
  # shellcheck disable=SC2086  # SERVER_ARGS is a list of options
  "$server" --source "$source" ${SERVER_ARGS:-} --port 0 --port-file "$work/port" --max-clients "$n" > "$work/server.log" 2>&1 &
  pid=$!
  for _ in $(seq 100); do [ -s "$work/port" ] && break; sleep 0.1; done
  clients=()
  for i in $(seq "$n"); do
    "$client" --connect "127.0.0.1:$(cat "$work/port")" --condition "$condition" --gaze "scanpath:$i" \
      --no-render --frames "$frames" --stats-json "$work/c$i.json" > "$work/c$i.log" 2>&1 &
    clients+=($!)
  done
  for c in "${clients[@]}"; do wait "$c" || true; done
  kill "$pid" 2> /dev/null || true
  wait "$pid" 2> /dev/null || true
  /usr/bin/python3 - "$n" "$work" <<'PY'
import glob, json, statistics as st, sys
n, work = int(sys.argv[1]), sys.argv[2]
runs = [json.load(open(p)) for p in sorted(glob.glob(f"{work}/c*.json"))]
fps = [r["frames_rendered"] / r["wall_s"] for r in runs]
e2e = [r["e2e_ms"]["median"] for r in runs]
drop = [r["frames_dropped"] for r in runs]
print(f"| {n} ({len(runs)} finished) | {st.median(fps):.1f}, {min(fps):.1f} | {st.median(e2e):.1f}, {max(e2e):.1f} | {st.median(drop):.0f} |")
PY
done
