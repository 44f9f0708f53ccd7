#include "core/thread_priority.h"

#include <cerrno>
#include <cstring>
#include <string>
#include <thread>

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

void RunHalvesOnTwoThreads(int n, int nice, const std::function<void(int, int)>& rows) {
  const int mid = n / 2;
  if (nice > 0) {
    // Fresh threads each call: a thread's nice value cannot be lowered back without privilege.
    // (A failure leaves the thread at the caller's priority: the work is the same.)
    auto background = [&](int begin, int end) {
      (void)LowerThisThreadsPriority(nice);
      rows(begin, end);
    };
    std::thread upper(background, 0, mid), lower(background, mid, n);
    upper.join();
    lower.join();
    return;
  }
  std::thread lower(rows, mid, n);
  rows(0, mid);
  lower.join();
}

}  // namespace fr
