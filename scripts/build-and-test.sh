#!/usr/bin/env bash
# Builds the project and runs the whole test suite through CTest.
#   scripts/build-and-test.sh            RelWithDebInfo build in build/
#   scripts/build-and-test.sh --asan     AddressSanitizer + UBSan build in build-asan/
#   scripts/build-and-test.sh --tsan     ThreadSanitizer build in build-tsan/ of the streaming
#                                        tests (the multi-threaded server and client) and of the
#                                        parallel reconstruction, with tests/tsan.supp for the
#                                        uninstrumented libraries
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/install-deps.sh

build_dir=build
flags=(-DCMAKE_BUILD_TYPE=RelWithDebInfo)
targets=()
tests=""
case "${1:-}" in
  # Sanitizer builds are optimised (-O2 -g): the streaming tests encode real frames.
  --asan) build_dir=build-asan; flags=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DFR_SANITIZE_ADDRESS_UNDEFINED=ON -DFR_BUILD_BENCH=OFF) ;;
  --tsan)
    build_dir=build-tsan
    flags=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DFR_SANITIZE_THREAD=ON -DFR_BUILD_BENCH=OFF)
    targets=(--target streaming_test hardening_test tls_test rate_control_test core_test reconstruction_test)
    tests="StreamModeTest|StreamingTest|ObjectStreamingTest|HardeningTest|ConnectionTest|HostileServerTest|TlsModeTest|TlsTest|RateControllerTest|ParallelExecutorTest|TheReconstructionIsTheSameForAnyNumberOfWorkers"
    ;;
  "") ;;
  *) echo "usage: $0 [--asan|--tsan]" >&2; exit 2 ;;
esac

# Relative paths in ccache's hashes, so that a fresh clone elsewhere reuses the cache.
export CCACHE_BASEDIR="$root"
# Set before the build too: test discovery runs the test binaries.
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
export TSAN_OPTIONS="${TSAN_OPTIONS:-suppressions=$root/tests/tsan.supp:halt_on_error=1:second_deadlock_stack=1}"
# FR_WARNINGS_AS_ERRORS=ON (as .ci/run sets it): any compiler warning fails the build.
flags+=(-DFR_WARNINGS_AS_ERRORS="${FR_WARNINGS_AS_ERRORS:-OFF}")
cmake -S . -B "$build_dir" -G Ninja "${flags[@]}"
cmake --build "$build_dir" -j "$(nproc)" "${targets[@]}"
if [ -n "$tests" ]; then
  ctest --test-dir "$build_dir" --output-on-failure -j "$(nproc)" -R "$tests"
else
  ctest --test-dir "$build_dir" --output-on-failure -j "$(nproc)"
fi
