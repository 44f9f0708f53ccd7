// The window client's run-time keys and title line, as logic without a window (tested alone):
//   c / C   next / previous condition      o   next object filter
//   g       gaze overlay on / off          h   print the keys
// plus the camera keys the window already has (WASD QE, right mouse button to look, Esc).
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace fr {

struct WindowAction {
  std::optional<std::string> condition;      // switch to this condition
  std::optional<std::string> object_filter;  // ParseObjectFilter syntax ("" = all objects)
  std::optional<std::string> print;          // text for stdout
};

class WindowControls {
 public:
  // `conditions`: the server's table (Welcome), in its order; `current` the session's.
  WindowControls(std::vector<std::string> conditions, const std::string& current,
                 const std::string& object_filter);
  // A key press (GLFW key code: upper-case ASCII for letters; `shift` held).
  WindowAction OnKey(int key, bool shift);
  bool overlay() const { return overlay_; }
  const std::string& condition() const { return conditions_[condition_]; }
  const std::string& object_filter() const { return filters_[filter_]; }
  static std::string Help();

 private:
  std::vector<std::string> conditions_;
  std::vector<std::string> filters_;
  std::size_t condition_ = 0, filter_ = 0;
  bool overlay_ = true;
};

// "user_client — F2 | 29.8 fps | e2e 23 ms | 4.1 MB/s | filter all | h: keys".
std::string WindowTitle(const std::string& condition, const std::string& object_filter, double fps,
                        double e2e_ms, double mb_per_s);

}  // namespace fr
