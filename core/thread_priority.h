// Scheduling priority of the calling thread: background work (the emulated camera) beneath the
// latency-critical pipeline on the same cores.
#pragma once

#include "core/status.h"

namespace fr {

// Sets the calling thread's nice value to `nice` (0..19; higher = lower priority). On Linux the
// nice value is per thread (setpriority on the thread id). Raising it needs no privilege; going
// back below the current value does (RLIMIT_NICE), so a thread lowered once stays lowered: lower
// threads made for the purpose, not a shared worker.
Status LowerThisThreadsPriority(int nice);

// The calling thread's nice value.
int ThisThreadsNice();

}  // namespace fr
