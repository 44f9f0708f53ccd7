// ElasticFusion / Kintinuous raw logs (.klg), read and written.
//
// Layout (little-endian): int32 frame_count, then per frame: int64 timestamp (microseconds),
// int32 depth_size, int32 image_size, depth bytes, image bytes. Depth is 16-bit millimetres,
// zlib-compressed (or raw when depth_size == width*height*2); the image is JPEG (or raw RGB when
// image_size == width*height*3, or absent when 0). The format stores neither resolution nor
// intrinsics: width/height come from SourceOptions (default 640x480); intrinsics from
// SourceOptions::intrinsics, else a sidecar `<file>.calibration.txt` ("fx fy cx cy", written by
// KlgWriter), else the "tum" preset. KlgWriter also writes `<file>.gt.freiburg` when the frames
// carry poses, and KlgSource reads it back.
#pragma once

#include <cstdint>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "core/status.h"
#include "remote_server/sources/dataset_io.h"
#include "remote_server/sources/rgbd_source.h"
#include "remote_server/sources/source_options.h"

namespace fr {

class KlgSource final : public RgbdSource {
 public:
  // Indexes every frame header. A log whose tail is truncated still opens: frames up to the
  // last complete one read normally, later ones fail with kMalformed naming the frame.
  static StatusOr<std::unique_ptr<KlgSource>> Open(const std::string& path,
                                                   const SourceOptions& options,
                                                   const std::string& uri);

  const SourceInfo& info() const override { return info_; }
  StatusOr<RgbdFrame> ReadFrame(std::int64_t index) override;

  // Frames whose bytes are all in the file (== info().frame_count unless truncated).
  std::int64_t complete_frames() const { return static_cast<std::int64_t>(offsets_.size()); }
  const std::string& truncation_reason() const { return truncation_reason_; }

 private:
  struct FrameRecord {
    std::int64_t offset = 0;  // of the frame's payload (after its 16-byte header)
    std::int64_t timestamp_us = 0;
    std::int32_t depth_size = 0;
    std::int32_t image_size = 0;
  };
  KlgSource() = default;

  std::string path_;
  std::ifstream file_;
  SourceInfo info_;
  double depth_scale_ = 1000.0;
  std::vector<FrameRecord> offsets_;
  std::string truncation_reason_;
  std::vector<dataset_io::StampedPose> trajectory_;
};

struct KlgWriterOptions {
  int jpeg_quality = 95;      // 1..100
  int zlib_level = 1;         // 0..9; 1 = Z_BEST_SPEED, as the loggers do for live capture
  double depth_scale = 1000;  // stored units per metre; ElasticFusion expects millimetres
  Status Validate() const;
};

class KlgWriter {
 public:
  // Creates `path` (truncating it) and writes the intrinsics sidecar.
  static StatusOr<std::unique_ptr<KlgWriter>> Create(const std::string& path,
                                                     const CameraIntrinsics& intrinsics,
                                                     const KlgWriterOptions& options = {});
  ~KlgWriter();

  // Appends one frame; its size must match the intrinsics given to Create().
  Status Append(const RgbdFrame& frame);
  // Writes the final frame count (and the pose sidecar). Called by the destructor if needed.
  Status Close();

  std::int64_t frames_written() const { return frames_; }

 private:
  KlgWriter() = default;
  std::string path_;
  std::ofstream out_;
  CameraIntrinsics intrinsics_;
  KlgWriterOptions options_;
  std::int64_t frames_ = 0;
  std::vector<dataset_io::StampedPose> poses_;
  bool closed_ = false;
};

}  // namespace fr
