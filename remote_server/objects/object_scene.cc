#include "remote_server/objects/object_scene.h"

namespace fr::objects {

SceneObjects MakeSceneObjects(const FrameObjects& objects,
                              const std::vector<std::uint32_t>& pixels) {
  SceneObjects out;
  out.instances = objects.instances;
  out.segmentation_ms = objects.segmentation_ms;
  out.merge_ms = objects.merge_ms;
  out.detection_source_index = objects.detection_source_index;
  out.point_instance.resize(pixels.size());
  out.point_in_segment.resize(pixels.size());
  const auto* instance = objects.instance_map.ptr<std::uint16_t>();
  const auto* segment = objects.in_segment.ptr<std::uint8_t>();
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    out.point_instance[i] = instance[pixels[i]];
    out.point_in_segment[i] = segment[pixels[i]] != 0 ? 1 : 0;
  }
  return out;
}

}  // namespace fr::objects
