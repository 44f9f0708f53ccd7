#!/usr/bin/env bash
# The link benchmarks of docs/streaming.md: fr_bench through emulated links (needs root for the
# network namespace), fixed conditions with and without latency-bounded sending, `auto`, a
# capacity step, an added delay, every sequence available, and BBR against CUBIC.
#   scripts/link-benchmarks.sh [out-dir]       (default out/links; ~20 minutes)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
out="${1:-out/links}"
bench=build/bench/fr_bench
[ -x "$bench" ] || { echo "build first: bash scripts/build-and-test.sh" >&2; exit 1; }
data=../shared/datasets
icl="icl:$data/icl_nuim_livingroom1"
kitchen="7scenes:$data/7scenes_redkitchen"
common=(--positions 1 --frames 300 --width 720 --height 800 --quality-samples 4 --no-plots)
run() {  # name source conditions [fr_bench args...]
  local name=$1 source=$2 conditions=$3
  shift 3
  echo "== $name"
  "$bench" --source "$source" --conditions "$conditions" "${common[@]}" --out "$out/$name" "$@" \
    > "$out/$name.log" 2>&1 || { echo "   failed: see $out/$name.log"; return 0; }
  grep -A$(( $(tr -cd , <<< "$conditions" | wc -c) + 3 )) "### Link" "$out/$name/report.md" | tail -n +3
}
mkdir -p "$out"
sources=(synthetic)
[ -d "$data/icl_nuim_livingroom1" ] && sources=("$icl" "${sources[@]}")
[ -d "$data/7scenes_redkitchen" ] && sources+=("$kitchen")
first="${sources[0]}"
# 1. The issue's table: fixed conditions, without and with latency-bounded sending.
run loopback "$first" F2,FREF,auto
run loopback_no_lowat "$first" F2,FREF --notsent-lowat 0
for rate in 100 50 20; do
  run "tbf${rate}_no_lowat" "$first" F0,F1,F2,FREF --link "rate=${rate}mbit" --notsent-lowat 0
  run "tbf${rate}" "$first" F0,F1,F2,FREF,auto --link "rate=${rate}mbit"
done
# The issue's own setup: the plain lo tbf (both directions in one bucket, 64 KiB MTU).
run tbf20_plain_lo "$first" F2,auto --link "rate=20mbit,mtu=65536,both"
run tbf20_plain_lo_no_lowat "$first" F2 --link "rate=20mbit,mtu=65536,both" --notsent-lowat 0
# 2. A step 50 -> 10 -> 50 Mbit/s (timeline plot), and 20 ms one-way delay.
"$bench" --source "$first" --conditions auto --positions 1 --frames 900 --width 720 --height 800 \
  --quality-samples 1 --link "rate=50mbit@0s,10mbit@10s,50mbit@20s" --out "$out/step" > "$out/step.log" 2>&1
run tbf20_delay20 "$first" F2,auto --link "rate=20mbit,delay=20ms"
# 3. Every sequence at 20 Mbit/s; BBR against CUBIC.
for s in "${sources[@]}"; do run "seq_$(echo "$s" | cut -d: -f1)" "$s" F2,auto --link rate=20mbit; done
run tbf20_cubic "$first" F2,auto --link rate=20mbit --tcp-congestion cubic
echo "reports under $out/"
