#include "core/frame_memory.h"

#include <string>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "core/validate.h"

namespace fr {

Status FrameMemoryPolicy::Validate() const {
  // glibc refuses an mmap threshold above HEAP_MAX_SIZE / 2 (32 MB on 64-bit).
  FR_RETURN_IF_ERROR(RequireInRange("mmap_threshold_bytes",
                                    static_cast<double>(mmap_threshold_bytes), 128.0 * 1024,
                                    32.0 * 1024 * 1024));
  if (trim_threshold_bytes < mmap_threshold_bytes)
    return InvalidArgumentError("trim_threshold_bytes must be at least mmap_threshold_bytes");
  return Status::Ok();
}

Status KeepFrameMemoryForReuse(const FrameMemoryPolicy& policy) {
  FR_RETURN_IF_ERROR(policy.Validate());
#if defined(__GLIBC__)
  if (mallopt(M_MMAP_THRESHOLD, static_cast<int>(policy.mmap_threshold_bytes)) != 1)
    return InternalError("mallopt(M_MMAP_THRESHOLD) refused " +
                         std::to_string(policy.mmap_threshold_bytes));
  if (mallopt(M_TRIM_THRESHOLD, static_cast<int>(policy.trim_threshold_bytes)) != 1)
    return InternalError("mallopt(M_TRIM_THRESHOLD) refused " +
                         std::to_string(policy.trim_threshold_bytes));
  return Status::Ok();
#else
  return UnavailableError("the C library has no mallopt: frame memory is left to its defaults");
#endif
}

}  // namespace fr
