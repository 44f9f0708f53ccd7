#include "user_client/render/render_context.h"

namespace fr::gl {

void RenderContext::ShowRgba(const std::uint32_t* rgba) {
  const GlApi& gl = api();
  gl.Disable(GL_DEPTH_TEST);
  gl.UseProgram(0);
  gl.WindowPos2i(0, 0);
  gl.DrawPixels(width(), height(), GL_RGBA, GL_UNSIGNED_BYTE, rgba);
}

}  // namespace fr::gl
