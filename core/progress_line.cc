#include "core/progress_line.h"

#include <unistd.h>

#include "core/clock.h"

namespace fr {

ProgressLine::ProgressLine(std::string name, std::int64_t total, std::FILE* out,
                           std::optional<bool> terminal, double log_interval_s)
    : name_(std::move(name)),
      total_(total),
      out_(out),
      terminal_(terminal ? *terminal : isatty(fileno(out)) == 1),
      // A terminal line is cheap to rewrite; a log line is not.
      interval_us_((terminal_ ? 0.1 : log_interval_s) * 1e6),
      start_us_(SteadyNowMicros()) {}

void ProgressLine::Update(std::int64_t done, const std::string& what) {
  if (finished_) return;
  const bool last = total_ > 0 && done >= total_;
  const std::int64_t now = SteadyNowMicros();
  if (!last && now - (writes_ == 0 ? start_us_ : last_write_us_) < interval_us_) return;
  last_write_us_ = now;
  Write(done, what, last);
  finished_ = last;
}

void ProgressLine::Write(std::int64_t done, const std::string& what, bool last) {
  const double elapsed = (SteadyNowMicros() - start_us_) * 1e-6;
  char eta[48] = "";
  if (done > 0 && total_ > 0 && !last) {
    std::snprintf(eta, sizeof(eta), ", ETA %.0f s", elapsed / done * (total_ - done));
  }
  char line[512];
  std::snprintf(line, sizeof(line), "%s: %lld/%lld%s%s, %.0f s%s", name_.c_str(),
                static_cast<long long>(done), static_cast<long long>(total_),
                what.empty() ? "" : " ", what.c_str(), elapsed, eta);
  // On a terminal: back to the line's start, the text, and clear what a longer line left.
  if (terminal_) {
    std::fprintf(out_, "\r%s\x1b[K", line);
  } else {
    std::fprintf(out_, "%s\n", line);
  }
  if (terminal_ && last) std::fputc('\n', out_);
  std::fflush(out_);
  ++writes_;
}

}  // namespace fr
