// OpenSource(): the one entry point from a source URI to an RgbdSource.
//
//   icl:<dir>        ICL-NUIM frei_png layout         tum:<dir>      TUM RGB-D layout
//   7scenes:<dir>    7-Scenes / 3DMatch layout        klg:<file>     ElasticFusion raw log
//   open3d:<dir>     Open3D / Redwood layout          openni2[:<uri>] OpenNI2 camera or .oni
//   synthetic[:<scene>]  embedded room scene
//
// Query keys (?key=value&...) override `options`: depth_scale, max_gap_s, intrinsics, width,
// height, seed, frames.
#pragma once

#include <memory>
#include <string>

#include "remote_server/sources/rgbd_source.h"
#include "remote_server/sources/source_options.h"

namespace fr {

StatusOr<std::unique_ptr<RgbdSource>> OpenSource(const std::string& uri,
                                                 const SourceOptions& options = {});

}  // namespace fr
