#!/usr/bin/env bash
# What TLS costs: the same run over plain TCP and over TLS (a throw-away self-signed certificate),
# per condition — end-to-end latency from the client's stats, and the CPU time of server and
# client from /usr/bin/time. Loopback, no rendering (the cost is the cipher's, not the GPU's).
#   scripts/tls-cost.sh [source] [frames] [conditions]
#   (default: the ICL-NUIM living room when ../shared has it, else synthetic; 300 frames; F2,FREF)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
data=../shared/datasets
default_source=synthetic
[ -d "$data/icl_nuim_livingroom1" ] && default_source="icl:$data/icl_nuim_livingroom1"
source="${1:-$default_source}"
frames="${2:-300}"
conditions="${3:-F2,FREF}"
server=build/remote_server/remote_server
client=build/user_client/user_client
[ -x "$server" ] && [ -x "$client" ] || { echo "build first: bash scripts/build-and-test.sh" >&2; exit 1; }
[ -x /usr/bin/time ] || apt-get install -y -qq time > /dev/null
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
bash scripts/make-tls-cert.sh "$work/certs" > /dev/null  # names localhost and 127.0.0.1
cpu() { awk '{print $1 + $2}' "$1"; }  # user + system seconds
printf '| condition | transport | e2e median ms | e2e p95 ms | fps | server CPU s | client CPU s |\n'
printf '|---|---|---|---|---|---|---|\n'
for condition in ${conditions//,/ }; do
  for transport in tcp tls; do
    server_tls=() client_tls=()
    if [ "$transport" = tls ]; then
      server_tls=(--tls-cert "$work/certs/cert.pem" --tls-key "$work/certs/key.pem")
      client_tls=(--tls --tls-ca "$work/certs/cert.pem")
    fi
    rm -f "$work/port"
    /usr/bin/time -f '%U %S' -o "$work/server.time" "$server" --source "$source" --port 0 \
      --port-file "$work/port" --no-loop --exit-when-done --max-clients 1 "${server_tls[@]}" \
      > "$work/server.log" 2>&1 &
    server_pid=$!
    for _ in $(seq 100); do [ -s "$work/port" ] && break; sleep 0.1; done
    /usr/bin/time -f '%U %S' -o "$work/client.time" "$client" --connect "127.0.0.1:$(cat "$work/port")" \
      --condition "$condition" --no-render --frames "$frames" --stats-json "$work/stats.json" \
      "${client_tls[@]}" > "$work/client.log" 2>&1 || { echo "client failed:"; cat "$work/client.log"; }
    pkill -TERM -P "$server_pid" 2> /dev/null || true  # the server under time; time then reports
    wait "$server_pid" 2> /dev/null || true
    /usr/bin/python3 - "$work/stats.json" "$condition" "$transport" "$(cpu "$work/server.time")" \
      "$(cpu "$work/client.time")" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
fps = s["frames_rendered"] / s["wall_s"] if s.get("wall_s") else float("nan")
print(f"| {sys.argv[2]} | {sys.argv[3]} | {s['e2e_ms']['median']:.1f} | {s['e2e_ms']['p95']:.1f} "
      f"| {fps:.1f} | {float(sys.argv[4]):.1f} | {float(sys.argv[5]):.1f} |")
EOF
  done
done
