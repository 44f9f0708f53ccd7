// RenderContext: one GL context and its drawable, behind one interface for the two backends:
// OSMesa (off-screen, software: llvmpipe) and a GLFW window. The renderer only talks to this.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "user_client/render/gl_api.h"

namespace fr::gl {

// Input a window delivers (cursor in NDC, y up; WASD and mouse-look deltas).
struct WindowInput {
  std::function<void(float ndc_x, float ndc_y)> on_cursor;
  std::function<void(float dx_px, float dy_px)> on_look;  // right mouse button held
  std::function<void(int key)> on_key;                    // GLFW key codes, while held
  std::function<void(int key, bool shift)> on_press;      // GLFW key codes, once per press
};

class RenderContext {
 public:
  virtual ~RenderContext() = default;
  virtual int width() const = 0;
  virtual int height() const = 0;
  virtual const GlApi& api() const = 0;
  // Reads the finished frame as CV_8UC3 RGB, top row first.
  virtual void ReadRgb(cv::Mat* out) = 0;
  // Shows the frame (window) or waits for it (off-screen).
  virtual void Present() = 0;
  // Makes `rgba` (width x height RGBA, bottom row first) the frame, in place of what GL drew:
  // the image of CpuSplatter. A window draws it with glDrawPixels, so GL can draw over it; the
  // off-screen context copies it into its buffer, and GL drawing after it is not shown.
  virtual void ShowRgba(const std::uint32_t* rgba);
  // Window events; false when the window wants to close.
  virtual bool PollEvents() = 0;
  virtual std::string description() const = 0;
  // The window's title (off-screen: nothing).
  virtual void SetTitle(const std::string& title) { (void)title; }
};

StatusOr<std::unique_ptr<RenderContext>> CreateOffscreenContext(int width, int height);
StatusOr<std::unique_ptr<RenderContext>> CreateWindowContext(int width, int height,
                                                             const std::string& title,
                                                             WindowInput input);

}  // namespace fr::gl
