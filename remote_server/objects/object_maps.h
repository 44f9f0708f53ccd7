// ObjectMaps: one surfel map per object (thesis §4.3, multi-object SLAM), in the world frame.
// Each frame, every instance's pixels are fused into the map of its id at the camera pose the
// global reconstruction tracked (the background, id 0, is an object too); the streamed scene is
// the union of the object maps, each surfel labelled with its object. An object keeps the
// metadata (kind, class, box) of the last frame it was seen in.
#pragma once

#include <map>
#include <memory>

#include "remote_server/objects/object_types.h"
#include "remote_server/reconstruction/surfel_map.h"

namespace fr::objects {

class ObjectMaps {
 public:
  explicit ObjectMaps(const recon::SurfelMapOptions& options = {},
                      ParallelExecutor* pool = nullptr);

  // `level`: the frame's level-0 vertex/normal maps; `objects`: its instances (same size).
  void Fuse(const recon::PyramidLevel& level, const cv::Mat& rgb, const FrameObjects& objects,
            const Eigen::Isometry3f& T_world_camera, std::int32_t time);

  // Every object map's surfels (stable ones when `stable_only`, falling back to all for a map
  // with none stable yet) and the matching object layer.
  void Extract(bool stable_only, PointCloud* cloud, SceneObjects* layer) const;

  std::size_t object_count() const { return maps_.size(); }
  std::size_t surfel_count() const;
  const recon::SurfelMap* map(std::uint32_t id) const;

 private:
  struct Entry {
    ObjectInstance instance;
    std::unique_ptr<recon::SurfelMap> map;
  };
  recon::SurfelMapOptions options_;
  ParallelExecutor* pool_;
  std::map<std::uint32_t, Entry> maps_;
  recon::PyramidLevel masked_;
};

}  // namespace fr::objects
