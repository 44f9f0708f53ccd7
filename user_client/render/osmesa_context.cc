// Off-screen GL through OSMesa (Mesa's llvmpipe on this machine: software GL with a
// compatibility profile), rendering into memory we own.
#include <GL/osmesa.h>

#include <cstring>

#include <opencv2/imgproc.hpp>

#include "user_client/render/render_context.h"

namespace fr::gl {
namespace {

void* OsMesaLoader(const char* name) { return reinterpret_cast<void*>(OSMesaGetProcAddress(name)); }

class OsMesaContext final : public RenderContext {
 public:
  ~OsMesaContext() override {
    if (context_ != nullptr) OSMesaDestroyContext(context_);
  }

  Status Init(int width, int height) {
    width_ = width;
    height_ = height;
    const int attribs[] = {OSMESA_FORMAT,
                           OSMESA_RGBA,
                           OSMESA_DEPTH_BITS,
                           24,
                           OSMESA_PROFILE,
                           OSMESA_COMPAT_PROFILE,
                           0};
    context_ = OSMesaCreateContextAttribs(attribs, nullptr);
    if (context_ == nullptr) return UnavailableError("OSMesa: cannot create a GL context");
    buffer_.assign(static_cast<std::size_t>(width) * height * 4, 0);
    if (!OSMesaMakeCurrent(context_, buffer_.data(), GL_UNSIGNED_BYTE, width, height)) {
      return UnavailableError("OSMesa: cannot make the context current");
    }
    auto api = GlApi::Load(OsMesaLoader);
    if (!api.ok()) return api.status();
    api_ = *api;
    const char* renderer = reinterpret_cast<const char*>(api_.GetString(GL_RENDERER));
    const char* version = reinterpret_cast<const char*>(api_.GetString(GL_VERSION));
    description_ =
        std::string("OSMesa ") + (renderer ? renderer : "?") + ", GL " + (version ? version : "?");
    return Status::Ok();
  }

  int width() const override { return width_; }
  int height() const override { return height_; }
  const GlApi& api() const override { return api_; }
  void ReadRgb(cv::Mat* out) override {
    api_.Finish();
    const cv::Mat rgba(height_, width_, CV_8UC4, buffer_.data());
    cv::Mat flipped;
    cv::flip(rgba, flipped, 0);  // OSMesa's rows start at the bottom
    cv::cvtColor(flipped, *out, cv::COLOR_RGBA2RGB);
  }
  void Present() override { api_.Finish(); }
  void ShowRgba(const std::uint32_t* rgba) override {
    api_.Finish();
    std::memcpy(buffer_.data(), rgba, buffer_.size());
  }
  bool PollEvents() override { return true; }
  std::string description() const override { return description_; }

 private:
  OSMesaContext context_ = nullptr;
  std::vector<unsigned char> buffer_;
  int width_ = 0, height_ = 0;
  GlApi api_;
  std::string description_;
};

}  // namespace

StatusOr<std::unique_ptr<RenderContext>> CreateOffscreenContext(int width, int height) {
  if (width <= 0 || height <= 0 || width > 8192 || height > 8192) {
    return InvalidArgumentError("off-screen size must be in 1..8192, got " + std::to_string(width) +
                                "x" + std::to_string(height));
  }
  auto c = std::make_unique<OsMesaContext>();
  FR_RETURN_IF_ERROR(c->Init(width, height));
  return std::unique_ptr<RenderContext>(std::move(c));
}

}  // namespace fr::gl
