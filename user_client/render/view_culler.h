// ViewCuller: which points can leave a mark in the rendered view, so that the renderer hands
// the rasteriser only those. llvmpipe pays about 0.1 µs per point whether or not the point is
// seen (its vertex stage runs on the calling thread, docs/rendering.md), and the points a client
// holds are the camera's view, not the viewer's: a held block map is often half outside the
// head's frustum. The test is GL's own: a point is drawn when its centre lies inside some eye's
// clip volume (|x|, |y|, |z| <= w; GL discards a point, however wide, whose centre is outside —
// llvmpipe does, CpuSplatterTest), so dropping the others changes no pixel. No GL;
// tests/client/cpu_splatter_test.cc.
#pragma once

#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "user_client/render/point_renderer.h"

namespace fr::gl {

// GL's clip volume: where a point's centre must be for the point to be drawn.
inline bool InClipVolume(const Eigen::Vector4f& clip) {
  return std::abs(clip.x()) <= clip.w() && std::abs(clip.y()) <= clip.w() &&
         std::abs(clip.z()) <= clip.w();
}

class ViewCuller {
 public:
  // The view of `T_world_head` with `view`'s eyes on a `width` x `height` target.
  ViewCuller(const Eigen::Isometry3f& T_world_head, const RenderViewOptions& view, int width,
             int height);
  // True when the point (world frame) may cover a pixel of some eye.
  bool MayBeSeen(const Eigen::Vector3f& p_world) const {
    for (const Eigen::Matrix4f& m : clip_from_world_) {
      const Eigen::Vector4f c = m * p_world.homogeneous();
      if (InClipVolume(c)) return true;
    }
    return false;
  }

 private:
  std::vector<Eigen::Matrix4f> clip_from_world_;  // per eye
};

}  // namespace fr::gl
