// A GLFW window with a GL 2.1+ context; entry points come from glfwGetProcAddress.
#include <GLFW/glfw3.h>

#include <opencv2/imgproc.hpp>

#include "user_client/render/render_context.h"

namespace fr::gl {
namespace {

void* GlfwLoader(const char* name) { return reinterpret_cast<void*>(glfwGetProcAddress(name)); }

class GlfwContext final : public RenderContext {
 public:
  ~GlfwContext() override {
    if (window_ != nullptr) glfwDestroyWindow(window_);
    glfwTerminate();
  }

  Status Init(int width, int height, const std::string& title, WindowInput input) {
    input_ = std::move(input);
    if (!glfwInit()) return UnavailableError("GLFW: cannot initialise (no display?)");
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 2);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 1);
    window_ = glfwCreateWindow(width, height, title.c_str(), nullptr, nullptr);
    if (window_ == nullptr) return UnavailableError("GLFW: cannot open a window");
    glfwMakeContextCurrent(window_);
    glfwSwapInterval(0);
    glfwSetWindowUserPointer(window_, this);
    glfwSetCursorPosCallback(window_, [](GLFWwindow* w, double x, double y) {
      auto* self = static_cast<GlfwContext*>(glfwGetWindowUserPointer(w));
      int ww, wh;
      glfwGetWindowSize(w, &ww, &wh);
      if (self->input_.on_cursor && ww > 0 && wh > 0) {
        self->input_.on_cursor(static_cast<float>(2 * x / ww - 1),
                               static_cast<float>(1 - 2 * y / wh));
      }
      if (glfwGetMouseButton(w, GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS && self->input_.on_look &&
          self->has_last_) {
        self->input_.on_look(static_cast<float>(x - self->last_x_),
                             static_cast<float>(y - self->last_y_));
      }
      self->last_x_ = x, self->last_y_ = y, self->has_last_ = true;
    });
    glfwSetKeyCallback(window_, [](GLFWwindow* w, int key, int, int action, int mods) {
      auto* self = static_cast<GlfwContext*>(glfwGetWindowUserPointer(w));
      if (action == GLFW_PRESS && self->input_.on_press)
        self->input_.on_press(key, (mods & GLFW_MOD_SHIFT) != 0);
    });
    auto api = GlApi::Load(GlfwLoader);
    if (!api.ok()) return api.status();
    api_ = *api;
    return Status::Ok();
  }

  int width() const override {
    int w, h;
    glfwGetFramebufferSize(window_, &w, &h);
    return w;
  }
  int height() const override {
    int w, h;
    glfwGetFramebufferSize(window_, &w, &h);
    return h;
  }
  const GlApi& api() const override { return api_; }
  void ReadRgb(cv::Mat* out) override {
    const int w = width(), h = height();
    cv::Mat rgb(h, w, CV_8UC3);
    api_.PixelStorei(GL_PACK_ALIGNMENT, 1);
    api_.ReadPixels(0, 0, w, h, GL_RGB, GL_UNSIGNED_BYTE, rgb.data);
    cv::flip(rgb, *out, 0);
  }
  void Present() override { glfwSwapBuffers(window_); }
  bool PollEvents() override {
    glfwPollEvents();
    if (input_.on_key) {
      for (int key : {GLFW_KEY_W, GLFW_KEY_A, GLFW_KEY_S, GLFW_KEY_D, GLFW_KEY_Q, GLFW_KEY_E}) {
        if (glfwGetKey(window_, key) == GLFW_PRESS) input_.on_key(key);
      }
    }
    return !glfwWindowShouldClose(window_) && glfwGetKey(window_, GLFW_KEY_ESCAPE) != GLFW_PRESS;
  }
  std::string description() const override { return "GLFW window"; }
  void SetTitle(const std::string& title) override { glfwSetWindowTitle(window_, title.c_str()); }

 private:
  GLFWwindow* window_ = nullptr;
  GlApi api_;
  WindowInput input_;
  double last_x_ = 0, last_y_ = 0;
  bool has_last_ = false;
};

}  // namespace

StatusOr<std::unique_ptr<RenderContext>> CreateWindowContext(int width, int height,
                                                             const std::string& title,
                                                             WindowInput input) {
  auto c = std::make_unique<GlfwContext>();
  FR_RETURN_IF_ERROR(c->Init(width, height, title, std::move(input)));
  return std::unique_ptr<RenderContext>(std::move(c));
}

}  // namespace fr::gl
