#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (every project library instrumented for coverage, ASan
# and UBSan; fuzz/CMakeLists.txt) and runs each on a scratch copy of its seed corpus.
#   scripts/fuzz.sh                       15 s per target (what .ci/run does)
#   scripts/fuzz.sh --seconds 120         longer
#   scripts/fuzz.sh --runs 10000000       a fixed number of executions per target
#   scripts/fuzz.sh --runs 1000000 draco_decode handshake     some targets only
# A crash, a sanitizer report or a broken invariant fails the script and leaves the input in
# out/fuzz/<target>/ (crash-*, leak-*, timeout-*). Executions per target go to
# out/fuzz/summary.txt.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
seconds=15
runs=""
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --runs) runs="$2"; shift 2 ;;
    -*) echo "usage: $0 [--seconds N | --runs N] [target...]" >&2; exit 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
bash scripts/install-deps.sh --fuzz
if ! command -v clang++ > /dev/null; then
  echo "fuzz: clang++ not found; skipping the fuzzers" >&2
  exit 0
fi
[ ${#targets[@]} -gt 0 ] || targets=(message_parser raw_decode draco_decode octree_framing assembler
                                     handshake ply_reader klg_reader open3d_metadata client_decode)
export CCACHE_BASEDIR="$root"
CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DFR_BUILD_FUZZERS=ON -DFR_BUILD_TESTS=OFF -DFR_BUILD_BENCH=OFF > /dev/null
cmake --build build-fuzz -j "$(nproc)" --target fuzzers
out="$root/out/fuzz"
mkdir -p "$out"
: > "$out/summary.txt"
scratch="$(mktemp -d /dev/shm/fr_fuzz.XXXXXX 2>/dev/null || mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
export TMPDIR="$scratch"  # the file-reader targets write their input here (tmpfs when possible)
status=0
for t in "${targets[@]}"; do
  mkdir -p "$scratch/$t" "$out/$t"
  cp fuzz/corpus/"$t"/* "$scratch/$t/"
  limit=(-max_total_time="$seconds")
  [ -n "$runs" ] && limit=(-runs="$runs")
  # The assembler's inputs are 8-byte records: 128 of them reach every bound, and longer inputs
  # only slow it (1.7 k executions/s at libFuzzer's 4096-byte default, 17 k at 1024).
  [ "$t" = assembler ] && limit+=(-max_len=1024)
  log="$out/$t.log"
  set +e
  ./build-fuzz/fuzz/fuzz_"$t" "$scratch/$t" "${limit[@]}" -rss_limit_mb=2048 -malloc_limit_mb=1024 \
    -timeout=10 -print_final_stats=1 -artifact_prefix="$out/$t/" > "$log" 2>&1
  rc=$?
  set -e
  execs=$(grep -m1 'stat::number_of_executed_units' "$log" | awk '{print $2}')
  rate=$(grep -m1 'stat::average_exec_per_sec' "$log" | awk '{print $2}')
  echo "$t: ${execs:-?} executions (${rate:-?}/s), exit $rc" | tee -a "$out/summary.txt"
  if [ $rc -ne 0 ]; then
    echo "fuzz: $t failed; see $log and $out/$t/" >&2
    grep -m3 -E 'ERROR|SUMMARY|invariant' "$log" >&2 || true
    status=1
  fi
done
exit $status
