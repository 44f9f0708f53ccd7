// OpenNI2Source: a live OpenNI2 camera (depth registered to colour, mirroring off, 640x480 at
// 30 Hz) or an .oni recording. Built when libopenni2-dev is present (FR_HAVE_OPENNI2).
#pragma once

#include <memory>
#include <string>

#include "remote_server/sources/rgbd_source.h"
#include "remote_server/sources/source_options.h"

namespace fr {

// `device`: empty = the first device; otherwise an OpenNI2 device URI or an .oni file path.
// Without a device: kUnavailable with OpenNI2's own reason. Live frames ignore gaps in the
// index passed to ReadFrame (see RgbdSource).
StatusOr<std::unique_ptr<RgbdSource>> OpenOpenNI2Source(const std::string& device,
                                                        const SourceOptions& options,
                                                        const std::string& uri);

}  // namespace fr
