#include "remote_server/sources/openni2_source.h"

#ifdef FR_HAVE_OPENNI2
#include <OpenNI.h>

#include <cstring>
#include <opencv2/imgproc.hpp>

#include "remote_server/sources/dataset_io.h"
#endif

namespace fr {

#ifdef FR_HAVE_OPENNI2
namespace {

std::string OniError(const std::string& what) {
  return what + ": " + openni::OpenNI::getExtendedError();
}

class OpenNI2Source final : public RgbdSource {
 public:
  ~OpenNI2Source() override {
    depth_.stop();
    colour_.stop();
    depth_.destroy();
    colour_.destroy();
    device_.close();
    openni::OpenNI::shutdown();
  }

  Status Start(const std::string& device, const SourceOptions& options, const std::string& uri) {
    if (openni::OpenNI::initialize() != openni::STATUS_OK) {
      return UnavailableError(OniError("OpenNI2 initialisation failed"));
    }
    const char* device_uri = device.empty() ? openni::ANY_DEVICE : device.c_str();
    if (device_.open(device_uri) != openni::STATUS_OK) {
      return UnavailableError(OniError("openni2: no device could be opened (" +
                                       (device.empty() ? std::string("any device") : device) +
                                       ")"));
    }
    is_file_ = device_.isFile();
    if (depth_.create(device_, openni::SENSOR_DEPTH) != openni::STATUS_OK ||
        colour_.create(device_, openni::SENSOR_COLOR) != openni::STATUS_OK) {
      return UnavailableError(OniError("openni2: the device has no depth or colour stream"));
    }
    if (!is_file_) {
      openni::VideoMode dm = depth_.getVideoMode();
      dm.setResolution(640, 480);
      dm.setFps(30);
      dm.setPixelFormat(openni::PIXEL_FORMAT_DEPTH_1_MM);
      openni::VideoMode cm = colour_.getVideoMode();
      cm.setResolution(640, 480);
      cm.setFps(30);
      cm.setPixelFormat(openni::PIXEL_FORMAT_RGB888);
      if (depth_.setVideoMode(dm) != openni::STATUS_OK ||
          colour_.setVideoMode(cm) != openni::STATUS_OK) {
        return UnavailableError(OniError("openni2: 640x480 at 30 Hz is not supported"));
      }
      if (device_.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR)) {
        device_.setImageRegistrationMode(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR);
      }
      device_.setDepthColorSyncEnabled(true);
      depth_.setMirroringEnabled(false);
      colour_.setMirroringEnabled(false);
    }
    if (depth_.start() != openni::STATUS_OK || colour_.start() != openni::STATUS_OK) {
      return UnavailableError(OniError("openni2: streams failed to start"));
    }
    const openni::VideoMode dm = depth_.getVideoMode();
    depth_mm_per_unit_ = dm.getPixelFormat() == openni::PIXEL_FORMAT_DEPTH_100_UM ? 0.1 : 1.0;
    scale_ = options.depth_scale > 0.0 ? options.depth_scale : 1000.0;
    CameraIntrinsics k;
    k.width = dm.getResolutionX();
    k.height = dm.getResolutionY();
    if (!options.intrinsics.empty()) {
      FR_ASSIGN_OR_RETURN(
          k, dataset_io::ResolveIntrinsicsOverride(options.intrinsics, k.width, k.height));
    } else {
      // From the colour stream's field of view (the depth is registered to it).
      const double hfov = colour_.getHorizontalFieldOfView();
      const double vfov = colour_.getVerticalFieldOfView();
      k.fx = k.width / (2.0 * std::tan(hfov / 2.0));
      k.fy = k.height / (2.0 * std::tan(vfov / 2.0));
      k.cx = (k.width - 1) / 2.0;
      k.cy = (k.height - 1) / 2.0;
    }
    info_.uri = uri;
    info_.kind = "openni2";
    info_.intrinsics = k;
    info_.frame_count = is_file_ && device_.getPlaybackControl()
                            ? device_.getPlaybackControl()->getNumberOfFrames(depth_)
                            : -1;
    if (is_file_ && device_.getPlaybackControl()) {
      device_.getPlaybackControl()->setRepeatEnabled(false);
      device_.getPlaybackControl()->setSpeed(-1.0f);  // as fast as we read
    }
    info_.has_ground_truth = false;
    info_.nominal_rate_hz = dm.getFps() > 0 ? dm.getFps() : 30.0;
    return Status::Ok();
  }

  const SourceInfo& info() const override { return info_; }

  StatusOr<RgbdFrame> ReadFrame(std::int64_t index) override {
    if (info_.frame_count >= 0 && index >= info_.frame_count) {
      return OutOfRangeError("openni2: frame " + std::to_string(index) + " is past the end");
    }
    openni::VideoFrameRef d, c;
    if (depth_.readFrame(&d) != openni::STATUS_OK || colour_.readFrame(&c) != openni::STATUS_OK) {
      return IoError(OniError("openni2: frame " + std::to_string(index) + ": read failed"));
    }
    const auto& k = info_.intrinsics;
    if (d.getWidth() != k.width || d.getHeight() != k.height || c.getWidth() != k.width ||
        c.getHeight() != k.height) {
      return MalformedError("openni2: frame " + std::to_string(index) + ": unexpected size");
    }
    RgbdFrame f;
    f.index = index;
    f.timestamp_us = static_cast<std::int64_t>(d.getTimestamp());
    f.intrinsics = k;
    const cv::Mat raw(k.height, k.width, CV_16UC1, const_cast<void*>(d.getData()),
                      d.getStrideInBytes());
    raw.convertTo(f.depth_m, CV_32FC1, depth_mm_per_unit_ * 1000.0 / scale_ / 1000.0);
    const cv::Mat rgb(k.height, k.width, CV_8UC3, const_cast<void*>(c.getData()),
                      c.getStrideInBytes());
    f.rgb = rgb.clone();
    return f;
  }

 private:
  openni::Device device_;
  openni::VideoStream depth_, colour_;
  SourceInfo info_;
  bool is_file_ = false;
  double depth_mm_per_unit_ = 1.0;
  double scale_ = 1000.0;
};

}  // namespace

StatusOr<std::unique_ptr<RgbdSource>> OpenOpenNI2Source(const std::string& device,
                                                        const SourceOptions& options,
                                                        const std::string& uri) {
  auto src = std::make_unique<OpenNI2Source>();
  FR_RETURN_IF_ERROR(src->Start(device, options, uri));
  return std::unique_ptr<RgbdSource>(std::move(src));
}

#else

StatusOr<std::unique_ptr<RgbdSource>> OpenOpenNI2Source(const std::string& /*device*/,
                                                        const SourceOptions& /*options*/,
                                                        const std::string& uri) {
  return UnavailableError(uri +
                          ": this build has no OpenNI2 support (install libopenni2-dev "
                          "and reconfigure)");
}

#endif

}  // namespace fr
