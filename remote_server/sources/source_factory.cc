#include "remote_server/sources/source_factory.h"

#include "remote_server/sources/klg_log.h"
#include "remote_server/sources/noisy_depth_source.h"
#include "remote_server/sources/open3d_source.h"
#include "remote_server/sources/openni2_source.h"
#include "remote_server/sources/seven_scenes_source.h"
#include "remote_server/sources/source_uri.h"
#include "remote_server/sources/synthetic_source.h"
#include "remote_server/sources/tum_layout_source.h"

namespace fr {
namespace {

template <typename T>
StatusOr<std::unique_ptr<RgbdSource>> Upcast(StatusOr<std::unique_ptr<T>> s) {
  if (!s.ok()) return s.status();
  return std::unique_ptr<RgbdSource>(std::move(s).value());
}

// The recorded formats: dataset folders and .klg logs.
StatusOr<std::unique_ptr<RgbdSource>> OpenRecorded(const SourceUri& uri,
                                                   const SourceOptions& options,
                                                   const std::string& text) {
  if (uri.scheme == "icl" || uri.scheme == "tum") {
    const auto flavour =
        uri.scheme == "icl" ? TumLayoutSource::Flavour::kIclNuim : TumLayoutSource::Flavour::kTum;
    return Upcast(TumLayoutSource::Open(uri.path, flavour, options, text));
  }
  if (uri.scheme == "7scenes") return Upcast(SevenScenesSource::Open(uri.path, options, text));
  if (uri.scheme == "open3d") return Upcast(Open3dSource::Open(uri.path, options, text));
  return Upcast(KlgSource::Open(uri.path, options, text));
}

}  // namespace

StatusOr<std::unique_ptr<RgbdSource>> OpenSource(const std::string& text,
                                                 const SourceOptions& base_options) {
  FR_ASSIGN_OR_RETURN(const SourceUri uri, SourceUri::Parse(text));
  SourceOptions options = base_options;
  FR_RETURN_IF_ERROR(uri.ApplyQuery(&options));
  const bool needs_path = uri.scheme == "icl" || uri.scheme == "tum" || uri.scheme == "7scenes" ||
                          uri.scheme == "open3d" || uri.scheme == "klg";
  if (needs_path && uri.path.empty()) {
    return InvalidArgumentError("source URI '" + text + "': " + uri.scheme +
                                ": needs a path, e.g. " + uri.scheme + ":/data/sequence");
  }
  // Only 7-Scenes folders store a Kinect's colour unregistered; every other source delivers it
  // on the depth pixels already, and resampling it again would misplace it.
  if (options.colour_camera == "kinect1" && uri.scheme != "7scenes") {
    return InvalidArgumentError("source URI '" + text + "': colour=kinect1 applies to 7scenes " +
                                "folders only (" + uri.scheme + " stores colour registered)");
  }
  if (!options.depth_folder.empty() && uri.scheme != "open3d") {
    return InvalidArgumentError("source URI '" + text + "': depth=" + options.depth_folder +
                                " applies to open3d folders only");
  }
  if (uri.scheme == "synthetic") return Upcast(SyntheticSource::Open(uri.path, options, text));
  if (uri.scheme == "openni2") {
    // A live camera's depth is a sensor's already; the model is for clean renders.
    if (options.depth_noise != "none") {
      return InvalidArgumentError("source URI '" + text +
                                  "': noise= applies to recorded and synthetic sources, not a "
                                  "live camera");
    }
    return OpenOpenNI2Source(uri.path, options, text);
  }
  FR_ASSIGN_OR_RETURN(std::unique_ptr<RgbdSource> recorded, OpenRecorded(uri, options, text));
  if (options.depth_noise == "kinect") {
    return std::unique_ptr<RgbdSource>(
        std::make_unique<NoisyDepthSource>(std::move(recorded), options.seed));
  }
  return recorded;
}

}  // namespace fr
