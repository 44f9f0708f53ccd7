// Scheduling priority of the calling thread: background work (the emulated camera) beneath the
// latency-critical pipeline on the same cores.
#pragma once

#include <functional>

#include "core/status.h"

namespace fr {

// Sets the calling thread's nice value to `nice` (0..19; higher = lower priority). On Linux the
// nice value is per thread (setpriority on the thread id). Raising it needs no privilege; going
// back below the current value does (RLIMIT_NICE), so a thread lowered once stays lowered: lower
// threads made for the purpose, not a shared worker.
Status LowerThisThreadsPriority(int nice);

// The calling thread's nice value.
int ThisThreadsNice();

// Calls rows(begin, end) for the two halves of [0, n) on two threads and returns when both are
// done. With nice > 0 both halves run on fresh threads lowered to `nice` (the caller is never
// lowered); otherwise the caller takes the first half. Per-frame image work of the emulated
// camera (ray casting, its noise model) uses this so it stays beneath the pipeline it feeds.
void RunHalvesOnTwoThreads(int n, int nice, const std::function<void(int begin, int end)>& rows);

}  // namespace fr
