#include <cstdio>

#include "core/log.h"
#include "remote_server/tools/rgbd_log/commands.h"

namespace fr::rgbd_log {

int Fail(const Status& s) {
  std::fprintf(stderr, "rgbd_log: %s\n", s.ToString().c_str());
  return 1;
}

void LogSkip(const Status& s) { log::Warn("rgbd_log: skipped bad frame: {}", s.ToString()); }

}  // namespace fr::rgbd_log
