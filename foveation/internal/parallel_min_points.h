// The smallest cloud a foveation pass splits over the executor's workers.
#pragma once

#include <cstddef>

namespace fr::foveation {

// Below this many points a pass over a cloud runs on the calling thread: waking a worker costs
// more than the split saves, and on a loaded machine the caller can wait a scheduler slice for
// it. Object conditions pass a frame's objects one by one, most of them a few thousand points:
// dispatching each to the pool made their partitioning stage twice FOV's on a busy host
// (foveation_bench BM_EncodeObjects, docs/objects.md).
inline constexpr std::size_t kParallelMinPoints = 20'000;

}  // namespace fr::foveation
