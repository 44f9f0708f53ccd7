#include "remote_server/sources/klg_log.h"
#include "core/validate.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <iomanip>

#include <zlib.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace fr {
namespace {

constexpr std::int64_t kMaxFrames = 100'000'000;
constexpr std::int64_t kHeaderBytes = 16;

template <typename T>
T ReadLe(const unsigned char* p) {
  // The project targets little-endian hosts (x86_64, aarch64); memcpy keeps it alignment-safe.
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

template <typename T>
void WriteLe(std::ofstream& out, T v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof(T));
}

std::string FrameWhere(const std::string& path, std::int64_t i) {
  return path + ": frame " + std::to_string(i);
}

}  // namespace

StatusOr<std::unique_ptr<KlgSource>> KlgSource::Open(const std::string& path,
                                                     const SourceOptions& options,
                                                     const std::string& uri) {
  if (!dataset_io::FileExists(path)) return NotFoundError(path + ": no such .klg file");
  auto src = std::unique_ptr<KlgSource>(new KlgSource());
  src->path_ = path;
  src->file_.open(path, std::ios::binary);
  if (!src->file_) return IoError(path + ": cannot open for reading");
  std::error_code ec;
  const auto file_size = static_cast<std::int64_t>(std::filesystem::file_size(path, ec));
  unsigned char head[kHeaderBytes];
  if (file_size < 4 || !src->file_.read(reinterpret_cast<char*>(head), 4)) {
    return MalformedError(path + ": too short for a .klg header (" + std::to_string(file_size) +
                          " bytes)");
  }
  const std::int32_t count = ReadLe<std::int32_t>(head);
  if (count < 0 || count > kMaxFrames) {
    return MalformedError(path + ": frame count " + std::to_string(count) + " is not in 0.." +
                          std::to_string(kMaxFrames));
  }
  std::int64_t offset = 4;
  for (std::int32_t i = 0; i < count; ++i) {
    if (offset + kHeaderBytes > file_size) {
      src->truncation_reason_ = FrameWhere(path, i) + ": truncated log, header at byte " +
                                std::to_string(offset) + " is past the end of the file (" +
                                std::to_string(file_size) + " bytes)";
      break;
    }
    src->file_.seekg(offset);
    src->file_.read(reinterpret_cast<char*>(head), kHeaderBytes);
    FrameRecord r;
    r.timestamp_us = ReadLe<std::int64_t>(head);
    r.depth_size = ReadLe<std::int32_t>(head + 8);
    r.image_size = ReadLe<std::int32_t>(head + 12);
    r.offset = offset + kHeaderBytes;
    if (r.depth_size <= 0 || r.image_size < 0) {
      src->truncation_reason_ = FrameWhere(path, i) + ": corrupt header (depth_size " +
                                std::to_string(r.depth_size) + ", image_size " +
                                std::to_string(r.image_size) + ")";
      break;
    }
    const std::int64_t end = r.offset + r.depth_size + r.image_size;
    if (end > file_size) {
      src->truncation_reason_ = FrameWhere(path, i) + ": truncated log, frame needs bytes up to " +
                                std::to_string(end) + " but the file has " +
                                std::to_string(file_size);
      break;
    }
    src->offsets_.push_back(r);
    offset = end;
  }
  src->file_.clear();

  src->depth_scale_ = options.depth_scale > 0.0 ? options.depth_scale : 1000.0;
  const int w = options.width, h = options.height;
  CameraIntrinsics k;
  const std::string calib = path + ".calibration.txt";
  if (!options.intrinsics.empty()) {
    FR_ASSIGN_OR_RETURN(k, dataset_io::ResolveIntrinsicsOverride(options.intrinsics, w, h));
  } else if (dataset_io::FileExists(calib)) {
    FR_ASSIGN_OR_RETURN(k, dataset_io::LoadIntrinsicsFile(calib, w, h));
  } else {
    FR_ASSIGN_OR_RETURN(k, IntrinsicsPreset("tum"));
    k.width = w, k.height = h;
  }
  const std::string gt = path + ".gt.freiburg";
  if (dataset_io::FileExists(gt)) {
    FR_ASSIGN_OR_RETURN(src->trajectory_, dataset_io::LoadTumTrajectory(gt));
  }
  src->info_.uri = uri;
  src->info_.kind = "klg";
  src->info_.intrinsics = k;
  src->info_.frame_count = count;
  src->info_.has_ground_truth = !src->trajectory_.empty();
  if (src->offsets_.size() >= 2) {
    // In double: the file's timestamps are arbitrary 64-bit values (a fuzzer found their
    // difference overflowing int64).
    const double span_s = (static_cast<double>(src->offsets_.back().timestamp_us) -
                           static_cast<double>(src->offsets_.front().timestamp_us)) *
                          1e-6;
    if (span_s > 0 && std::isfinite(span_s))
      src->info_.nominal_rate_hz = (src->offsets_.size() - 1) / span_s;
  }
  return src;
}

StatusOr<RgbdFrame> KlgSource::ReadFrame(std::int64_t index) {
  if (index < 0 || index >= info_.frame_count) {
    return OutOfRangeError(FrameWhere(path_, index) + " is past the end (" +
                           std::to_string(info_.frame_count) + " frames)");
  }
  if (index >= complete_frames()) return MalformedError(truncation_reason_);
  const FrameRecord& r = offsets_[index];
  const auto& k = info_.intrinsics;
  const std::size_t pixels = static_cast<std::size_t>(k.width) * k.height;
  std::vector<unsigned char> bytes(static_cast<std::size_t>(r.depth_size) + r.image_size);
  file_.seekg(r.offset);
  if (!file_.read(reinterpret_cast<char*>(bytes.data()), bytes.size())) {
    file_.clear();
    return IoError(FrameWhere(path_, index) + ": read failed");
  }
  cv::Mat depth_raw(k.height, k.width, CV_16UC1);
  if (static_cast<std::size_t>(r.depth_size) == pixels * 2) {
    std::memcpy(depth_raw.data, bytes.data(), pixels * 2);
  } else {
    uLongf out_len = static_cast<uLongf>(pixels * 2);
    const int rc = uncompress(depth_raw.data, &out_len, bytes.data(), r.depth_size);
    if (rc != Z_OK || out_len != pixels * 2) {
      return MalformedError(FrameWhere(path_, index) + ": depth does not inflate to " +
                            std::to_string(k.width) + "x" + std::to_string(k.height) +
                            " 16-bit pixels (zlib code " + std::to_string(rc) + ", " +
                            std::to_string(out_len) + " bytes; wrong width/height?)");
    }
  }
  RgbdFrame f;
  f.index = index;
  f.timestamp_us = r.timestamp_us;
  f.intrinsics = k;
  f.depth_m = dataset_io::DepthRawToMetres(depth_raw, depth_scale_);
  const unsigned char* image = bytes.data() + r.depth_size;
  if (r.image_size == 0) {
    f.rgb = cv::Mat(k.height, k.width, CV_8UC3, cv::Scalar(0, 0, 0));
  } else if (static_cast<std::size_t>(r.image_size) == pixels * 3) {
    f.rgb = cv::Mat(k.height, k.width, CV_8UC3);
    std::memcpy(f.rgb.data, image, pixels * 3);
  } else {
    // The header's size first: OpenCV allocates whatever a (hostile) header declares.
    const auto declared = dataset_io::JpegDimensions(image, static_cast<std::size_t>(r.image_size));
    if (!declared) {
      return MalformedError(FrameWhere(path_, index) + ": colour JPEG has no frame header");
    }
    if (declared->width != k.width || declared->height != k.height) {
      return MalformedError(FrameWhere(path_, index) + ": colour image is " +
                            std::to_string(declared->width) + "x" +
                            std::to_string(declared->height) + ", expected " +
                            std::to_string(k.width) + "x" + std::to_string(k.height));
    }
    const cv::Mat encoded(1, r.image_size, CV_8UC1, const_cast<unsigned char*>(image));
    const cv::Mat bgr = cv::imdecode(encoded, cv::IMREAD_COLOR);
    if (bgr.empty()) return MalformedError(FrameWhere(path_, index) + ": colour JPEG is corrupt");
    if (bgr.cols != k.width || bgr.rows != k.height) {
      return MalformedError(FrameWhere(path_, index) + ": colour image is " +
                            std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
                            ", expected " + std::to_string(k.width) + "x" +
                            std::to_string(k.height));
    }
    cv::cvtColor(bgr, f.rgb, cv::COLOR_BGR2RGB);
  }
  if (!trajectory_.empty()) {
    f.T_world_camera = dataset_io::PoseAt(trajectory_, r.timestamp_us * 1e-6, 0.02);
  }
  return f;
}

StatusOr<std::unique_ptr<KlgWriter>> KlgWriter::Create(const std::string& path,
                                                       const CameraIntrinsics& intrinsics,
                                                       const KlgWriterOptions& options) {
  FR_RETURN_IF_ERROR(intrinsics.Validate());
  FR_RETURN_IF_ERROR(options.Validate());
  if (options.jpeg_quality < 1 || options.jpeg_quality > 100) {
    return InvalidArgumentError("jpeg_quality must be in 1..100, got " +
                                std::to_string(options.jpeg_quality));
  }
  auto w = std::unique_ptr<KlgWriter>(new KlgWriter());
  w->path_ = path;
  w->intrinsics_ = intrinsics;
  w->options_ = options;
  w->out_.open(path, std::ios::binary | std::ios::trunc);
  if (!w->out_) return IoError(path + ": cannot open for writing");
  WriteLe<std::int32_t>(w->out_, 0);
  std::ofstream calib(path + ".calibration.txt");
  calib << std::setprecision(10) << intrinsics.fx << " " << intrinsics.fy << " " << intrinsics.cx
        << " " << intrinsics.cy;
  if (intrinsics.HasDistortion()) {
    calib << " " << intrinsics.k1 << " " << intrinsics.k2 << " " << intrinsics.p1 << " "
          << intrinsics.p2;
  }
  calib << "\n";
  if (!calib) return IoError(path + ".calibration.txt: cannot write");
  return w;
}

KlgWriter::~KlgWriter() {
  if (!closed_) (void)Close();
}

Status KlgWriter::Append(const RgbdFrame& frame) {
  if (closed_) return InternalError(path_ + ": Append after Close");
  if (frame.depth_m.type() != CV_32FC1 || frame.rgb.type() != CV_8UC3 ||
      frame.width() != intrinsics_.width || frame.height() != intrinsics_.height ||
      frame.rgb.size() != frame.depth_m.size()) {
    return InvalidArgumentError(path_ + ": frame " + std::to_string(frame.index) +
                                " does not match the log's " + std::to_string(intrinsics_.width) +
                                "x" + std::to_string(intrinsics_.height) + " RGB + float depth");
  }
  cv::Mat depth_raw(frame.height(), frame.width(), CV_16UC1);
  for (int v = 0; v < frame.height(); ++v) {
    const float* src = frame.depth_m.ptr<float>(v);
    auto* dst = depth_raw.ptr<std::uint16_t>(v);
    for (int u = 0; u < frame.width(); ++u) {
      const double units = std::round(static_cast<double>(src[u]) * options_.depth_scale);
      dst[u] = (src[u] > 0.0f && units < 65535.0) ? static_cast<std::uint16_t>(units) : 0;
    }
  }
  const uLong raw_len = static_cast<uLong>(depth_raw.total() * 2);
  std::vector<unsigned char> compressed(compressBound(raw_len));
  uLongf compressed_len = static_cast<uLongf>(compressed.size());
  if (compress2(compressed.data(), &compressed_len, depth_raw.data, raw_len, options_.zlib_level) !=
      Z_OK) {
    return InternalError(path_ + ": zlib compression failed");
  }
  cv::Mat bgr;
  cv::cvtColor(frame.rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<unsigned char> jpeg;
  if (!cv::imencode(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, options_.jpeg_quality})) {
    return InternalError(path_ + ": JPEG encoding failed");
  }
  WriteLe<std::int64_t>(out_, frame.timestamp_us);
  WriteLe<std::int32_t>(out_, static_cast<std::int32_t>(compressed_len));
  WriteLe<std::int32_t>(out_, static_cast<std::int32_t>(jpeg.size()));
  out_.write(reinterpret_cast<const char*>(compressed.data()), compressed_len);
  out_.write(reinterpret_cast<const char*>(jpeg.data()), jpeg.size());
  if (!out_) return IoError(path_ + ": write failed at frame " + std::to_string(frame.index));
  if (frame.T_world_camera) {
    poses_.push_back({frame.timestamp_us * 1e-6, *frame.T_world_camera});
  }
  ++frames_;
  return Status::Ok();
}

Status KlgWriter::Close() {
  if (closed_) return Status::Ok();
  closed_ = true;
  out_.seekp(0);
  WriteLe<std::int32_t>(out_, static_cast<std::int32_t>(frames_));
  out_.close();
  if (!out_) return IoError(path_ + ": could not finalise the log");
  if (!poses_.empty()) {
    std::ofstream gt(path_ + ".gt.freiburg");
    gt << std::fixed << std::setprecision(9);
    for (const auto& p : poses_) {
      const Eigen::Quaterniond q(p.T_world_camera.linear());
      const Eigen::Vector3d t = p.T_world_camera.translation();
      gt << std::setprecision(6) << p.t << std::setprecision(9) << " " << t.x() << " " << t.y()
         << " " << t.z() << " " << q.x() << " " << q.y() << " " << q.z() << " " << q.w() << "\n";
    }
    if (!gt) return IoError(path_ + ".gt.freiburg: cannot write");
  }
  return Status::Ok();
}

Status KlgWriterOptions::Validate() const {
  FR_RETURN_IF_ERROR(RequireInRange("klg.jpeg_quality", jpeg_quality, 1, 100));
  FR_RETURN_IF_ERROR(RequireInRange("klg.zlib_level", zlib_level, 0, 9));
  return RequirePositive("klg.depth_scale", depth_scale);
}

}  // namespace fr
