#include "core/thread_priority.h"

#include <cerrno>
#include <cstring>
#include <string>

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "core/validate.h"

namespace fr {
namespace {

id_t ThisThreadId() { return static_cast<id_t>(syscall(SYS_gettid)); }

}  // namespace

Status LowerThisThreadsPriority(int nice) {
  FR_RETURN_IF_ERROR(RequireInRange("nice", nice, 0, 19));
  if (setpriority(PRIO_PROCESS, ThisThreadId(), nice) != 0) {
    return InternalError("setpriority(" + std::to_string(nice) + "): " + std::strerror(errno));
  }
  return Status::Ok();
}

int ThisThreadsNice() {
  errno = 0;
  return getpriority(PRIO_PROCESS, ThisThreadId());  // -1 is a valid value; errno tells errors
}

}  // namespace fr
