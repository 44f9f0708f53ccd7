#include "user_client/window_controls.h"

#include <algorithm>
#include <cstdio>

namespace fr {

WindowControls::WindowControls(std::vector<std::string> conditions, const std::string& current,
                               const std::string& object_filter)
    : conditions_(std::move(conditions)),
      // The filters worth a key: everything, no background, the background alone; a filter
      // given on the command line joins the cycle.
      filters_({"", "drop:background", "background-only"}) {
  if (conditions_.empty()) conditions_.push_back(current);
  auto it = std::find(conditions_.begin(), conditions_.end(), current);
  if (it == conditions_.end()) {
    conditions_.insert(conditions_.begin(), current);
    it = conditions_.begin();
  }
  condition_ = static_cast<std::size_t>(it - conditions_.begin());
  auto f = std::find(filters_.begin(), filters_.end(), object_filter);
  if (f == filters_.end()) {
    filters_.push_back(object_filter);
    f = filters_.end() - 1;
  }
  filter_ = static_cast<std::size_t>(f - filters_.begin());
}

std::string WindowControls::Help() {
  return "keys: c / shift+c next / previous condition, o next object filter, g gaze overlay, "
         "h this help; WASD QE move, right mouse button look, Esc quit";
}

WindowAction WindowControls::OnKey(int key, bool shift) {
  WindowAction a;
  switch (key) {
    case 'C':
      condition_ = shift ? (condition_ + conditions_.size() - 1) % conditions_.size()
                         : (condition_ + 1) % conditions_.size();
      a.condition = conditions_[condition_];
      a.print = "condition " + conditions_[condition_];
      break;
    case 'O':
      filter_ = (filter_ + 1) % filters_.size();
      a.object_filter = filters_[filter_];
      a.print = "object filter " + (filters_[filter_].empty() ? "all" : filters_[filter_]);
      break;
    case 'G':
      overlay_ = !overlay_;
      a.print = std::string("gaze overlay ") + (overlay_ ? "on" : "off");
      break;
    case 'H':
      a.print = Help();
      break;
    default:
      break;
  }
  return a;
}

std::string WindowTitle(const std::string& condition, const std::string& object_filter, double fps,
                        double e2e_ms, double mb_per_s) {
  char line[256];
  std::snprintf(line, sizeof(line),
                "user_client - %s | %.1f fps | e2e %.0f ms | %.1f MB/s | filter %s | h: keys",
                condition.c_str(), fps, e2e_ms, mb_per_s,
                object_filter.empty() ? "all" : object_filter.c_str());
  return line;
}

}  // namespace fr
