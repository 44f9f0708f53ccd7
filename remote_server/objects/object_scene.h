// The object layer of a raw-mode scene: per back-projected point, its instance (from the frame's
// instance map) and its geometric-segment membership.
#pragma once

#include "remote_server/objects/object_types.h"

namespace fr::objects {

// `pixels`: each scene point's pixel index (BackProjector::Project). `objects`: that frame's
// FrameObjects.
SceneObjects MakeSceneObjects(const FrameObjects& objects,
                              const std::vector<std::uint32_t>& pixels);

}  // namespace fr::objects
