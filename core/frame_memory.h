// The C allocator's policy for frame-sized buffers, set once by a binary's main.
//
// Every frame allocates and frees buffers of a few MB (a 640x480 cloud's 3.7 MB of positions,
// Draco's attribute and encoder buffers). glibc serves blocks above its mmap threshold (128 kB
// at first) with a fresh mmap and returns them with munmap, and gives the top of its heap back to
// the kernel above the trim threshold, so each frame's buffers are new pages: the kernel faults
// and zeroes every page again, and the zero-fill of std::vector::resize runs on cold memory. On
// this VM that was 40 % of BM_DracoDecodeFref's samples (perf: memset 19 % under
// draco::DataBuffer::Update, the kernel's page fault path 20 %). Raising both thresholds keeps
// freed frame buffers in the heap for the next frame (docs/benchmarks.md, "Frame memory").
// The memory kept is bounded: at most `trim_threshold_bytes` of free heap per malloc arena.
#pragma once

#include <cstddef>

#include "core/status.h"

namespace fr {

struct FrameMemoryPolicy {
  // Blocks up to this size come from the heap, not their own mmap.
  // 16 MB: a 640x480 frame's cloud (3.7 MB of positions) and a 1440x1600 RGBA image (9.2 MB).
  std::size_t mmap_threshold_bytes = 16u << 20;
  // Free memory at the heap's top kept for reuse, per arena.
  std::size_t trim_threshold_bytes = 32u << 20;
  Status Validate() const;
};

// Applies `policy` to the process's allocator (glibc's mallopt); kUnavailable where the C
// library has no such knobs. Call before the threads that allocate frames start.
Status KeepFrameMemoryForReuse(const FrameMemoryPolicy& policy = {});

}  // namespace fr
