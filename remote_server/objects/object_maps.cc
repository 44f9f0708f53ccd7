#include "remote_server/objects/object_maps.h"

namespace fr::objects {

ObjectMaps::ObjectMaps(const recon::SurfelMapOptions& options, ParallelExecutor* pool)
    : options_(options), pool_(pool) {}

void ObjectMaps::Fuse(const recon::PyramidLevel& level, const cv::Mat& rgb,
                      const FrameObjects& objects, const Eigen::Isometry3f& T_world_camera,
                      std::int32_t time) {
  masked_.intrinsics = level.intrinsics;
  masked_.normal = level.normal;
  masked_.intensity = level.intensity;
  for (std::size_t k = 0; k < objects.instances.size(); ++k) {
    const ObjectInstance& inst = objects.instances[k];
    const cv::Mat mask = objects.instance_map == static_cast<int>(k);
    if (cv::countNonZero(mask) == 0) continue;
    masked_.vertex.create(level.vertex.size(), level.vertex.type());
    masked_.vertex.setTo(cv::Scalar::all(0));
    level.vertex.copyTo(masked_.vertex, mask);
    Entry& e = maps_[inst.id];
    if (e.map == nullptr) e.map = std::make_unique<recon::SurfelMap>(options_, pool_);
    e.instance = inst;
    e.map->Fuse(masked_, rgb, T_world_camera, time);
  }
}

void ObjectMaps::Extract(bool stable_only, PointCloud* cloud, SceneObjects* layer) const {
  cloud->clear();
  layer->instances.clear();
  layer->point_instance.clear();
  layer->point_in_segment.clear();
  for (const auto& [id, e] : maps_) {
    const PointCloud part = e.map->ExtractCloud(stable_only && e.map->stable_count() > 0);
    if (part.empty()) continue;
    const auto index = static_cast<std::uint16_t>(layer->instances.size());
    layer->instances.push_back(e.instance);
    cloud->positions.insert(cloud->positions.end(), part.positions.begin(), part.positions.end());
    cloud->colours_rgb.insert(cloud->colours_rgb.end(), part.colours_rgb.begin(),
                              part.colours_rgb.end());
    cloud->normals.insert(cloud->normals.end(), part.normals.begin(), part.normals.end());
    cloud->radii_m.insert(cloud->radii_m.end(), part.radii_m.begin(), part.radii_m.end());
    layer->point_instance.insert(layer->point_instance.end(), part.size(), index);
    // A geometric or semantic object's surfels count as segmented; the background's do not.
    layer->point_in_segment.insert(layer->point_in_segment.end(), part.size(),
                                   e.instance.kind == ObjectKind::kBackground ? 0 : 1);
  }
  if (layer->instances.empty() || layer->instances[0].kind != ObjectKind::kBackground) {
    // The encoder expects index 0 to be the background: give it one (possibly empty).
    layer->instances.insert(layer->instances.begin(), ObjectInstance{});
    for (auto& i : layer->point_instance) ++i;
  }
}

std::size_t ObjectMaps::surfel_count() const {
  std::size_t n = 0;
  for (const auto& [id, e] : maps_) n += e.map->size();
  return n;
}

const recon::SurfelMap* ObjectMaps::map(std::uint32_t id) const {
  const auto it = maps_.find(id);
  return it == maps_.end() ? nullptr : it->second.map.get();
}

}  // namespace fr::objects
