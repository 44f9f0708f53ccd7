// TumLayoutSource: ICL-NUIM "frei_png" and TUM RGB-D directories.
//
// Frames come from `associations.txt` ("t path t path", depth and colour recognised by their
// paths) or, when absent, from `rgb.txt` + `depth.txt` associated by nearest timestamp within
// SourceOptions::max_gap_s. Ground truth: `groundtruth.txt` or `*.gt.freiburg`, interpolated at
// the depth timestamp. Intrinsics: SourceOptions::intrinsics, else `calibration.txt` in the
// directory, else the preset ("icl" for icl:, "tum" for tum:). ICL-NUIM stamps frames with their
// numbers (0, 1, 2, ...): when every stamp of an icl: directory is an integer, stamps are read as
// frame numbers at 30 Hz; otherwise they are seconds.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "remote_server/sources/dataset_io.h"
#include "remote_server/sources/rgbd_source.h"
#include "remote_server/sources/source_options.h"

namespace fr {

class TumLayoutSource final : public RgbdSource {
 public:
  enum class Flavour { kIclNuim, kTum };

  // Indexes `dir`; fails when no frame list can be read or intrinsics are invalid.
  static StatusOr<std::unique_ptr<TumLayoutSource>> Open(const std::string& dir, Flavour flavour,
                                                         const SourceOptions& options,
                                                         const std::string& uri);

  const SourceInfo& info() const override { return info_; }
  StatusOr<RgbdFrame> ReadFrame(std::int64_t index) override;

 private:
  struct Entry {
    double t_depth = 0.0;
    std::string depth_path;  // inside dir_ (dataset_io::PathInsideDataset)
    std::string rgb_path;
  };
  TumLayoutSource() = default;

  std::string dir_;
  SourceInfo info_;
  double depth_scale_ = 5000.0;
  double stamp_to_seconds_ = 1.0;
  double max_gap_s_ = 0.02;
  std::vector<Entry> entries_;
  std::vector<dataset_io::StampedPose> trajectory_;
};

}  // namespace fr
