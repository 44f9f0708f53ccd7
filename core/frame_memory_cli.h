// --malloc-defaults for the mains that stream frames (header-only, like log_cli.h): unless it is
// given, the allocator keeps freed frame buffers for reuse (core/frame_memory.h).
#pragma once

#include <CLI/CLI.hpp>

#include "core/frame_memory.h"
#include "core/log.h"

namespace fr {

class FrameMemoryOption {
 public:
  void AddTo(CLI::App* app) {
    app->add_flag("--malloc-defaults", defaults_,
                  "leave glibc's allocator at its defaults (new pages for every frame's buffers; "
                  "by default freed frame buffers are kept for reuse, docs/benchmarks.md)");
  }
  // After parsing, before the pipeline's threads start.
  void Apply() const {
    if (defaults_) return;
    if (const Status s = KeepFrameMemoryForReuse(); !s.ok())
      log::Warn("frame memory: {}", s.message());
  }

 private:
  bool defaults_ = false;
};

}  // namespace fr
