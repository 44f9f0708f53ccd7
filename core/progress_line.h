// ProgressLine: the progress of a long run on stderr (or any stream), readable both on a
// terminal and in a log. On a terminal it rewrites one line in place, at most ten times a
// second; piped or redirected it prints a whole line every `log_interval_s` seconds and one at
// the end — never a line per step, which buried `rgbd_log fuse` logs under 300 lines a run.
#pragma once

#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>

namespace fr {

class ProgressLine {
 public:
  // `terminal`: whether `out` is a terminal; by default asked of the stream (isatty).
  ProgressLine(std::string name, std::int64_t total, std::FILE* out = stderr,
               std::optional<bool> terminal = std::nullopt, double log_interval_s = 5.0);
  // `done` of `total` steps; `what` names the current one. The last step (done == total)
  // always prints, and ends the line.
  void Update(std::int64_t done, const std::string& what = "");
  int lines_written() const { return writes_; }

 private:
  void Write(std::int64_t done, const std::string& what, bool last);

  std::string name_;
  std::int64_t total_;
  std::FILE* out_;
  bool terminal_;
  double interval_us_;
  std::int64_t start_us_, last_write_us_ = 0;
  int writes_ = 0;
  bool finished_ = false;
};

}  // namespace fr
