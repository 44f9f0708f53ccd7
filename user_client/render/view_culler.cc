#include "user_client/render/view_culler.h"

namespace fr::gl {

ViewCuller::ViewCuller(const Eigen::Isometry3f& T_world_head, const RenderViewOptions& view,
                       int width, int height) {
  for (const EyeView& e : EyeViews(T_world_head, view, width, height))
    clip_from_world_.push_back(e.proj * e.view);
}

}  // namespace fr::gl
