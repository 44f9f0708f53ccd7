#include "remote_server/streaming/frame_encoder.h"

#include <algorithm>
#include <atomic>
#include <numeric>

#include "core/clock.h"

namespace fr {

Status FrameEncoderOptions::Validate() const {
  FR_RETURN_IF_ERROR(foveation.Validate());
  return codec_options.Validate();
}

FrameEncoder::FrameEncoder(const FrameEncoderOptions& options, ParallelExecutor* executor)
    : options_(options), executor_(executor), sampler_(options.foveation, executor) {
  const std::size_t workers = executor != nullptr ? executor->workers() : 1;
  for (std::size_t w = 0; w < workers; ++w) {
    auto c = codec::MakeCodec(options.codec, options.codec_options);
    if (!c.ok()) {
      init_status_ = c.status();
      return;
    }
    codecs_.push_back(std::move(c).value());
  }
}

Status FrameEncoder::Encode(const SceneFrame& scene, const foveation::Gaze& gaze,
                            const foveation::Condition& condition, EncodedFrame* out) {
  FR_RETURN_IF_ERROR(init_status_);
  sampler_.Run(scene.cloud, gaze, condition, &foveated_);
  const StageTimer encode_timer;
  const std::size_t regions = foveated_.regions.size();
  if (regions > proto::kMaxRegions) {
    return ResourceExhaustedError("frame has " + std::to_string(regions) + " regions, more than " +
                                  std::to_string(proto::kMaxRegions));
  }
  out->frame_id = scene.frame_id;
  out->capture_time_us = scene.capture_time_us;
  out->chunks.resize(regions);
  std::vector<Status> status(regions);
  // Largest regions first, pulled by whichever worker is free: regions differ by 10x in size.
  std::vector<std::size_t> order(regions);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return foveated_.regions[a].cloud.size() > foveated_.regions[b].cloud.size();
  });
  std::atomic<std::size_t> next{0};
  auto work = [&](std::size_t worker, std::size_t, std::size_t) {
    for (std::size_t k = next++; k < regions; k = next++) {
      const std::size_t r = order[k];
      const auto& region = foveated_.regions[r];
      // Foveated quantisation: the fovea (voxel 0) quantises against v0, its acuity size.
      const double voxel = region.voxel_size_m > 0.0 ? region.voxel_size_m : foveated_.v0_m;
      status[r] = codecs_[worker]->Encode(region.cloud, voxel, &out->chunks[r].payload);
    }
  };
  if (executor_ != nullptr && regions > 1) {
    executor_->Run(executor_->workers(), work);
  } else {
    work(0, 0, 1);
  }
  const float encoding_ms = static_cast<float>(encode_timer.ElapsedMs());
  out->points = out->payload_bytes = 0;
  for (std::size_t r = 0; r < regions; ++r) {
    FR_RETURN_IF_ERROR(status[r]);
    const auto& region = foveated_.regions[r];
    proto::RegionChunk& c = out->chunks[r];
    c.frame_id = scene.frame_id;
    c.region_index = static_cast<std::uint16_t>(r);
    c.region_count = static_cast<std::uint16_t>(regions);
    c.capture_time_us = scene.capture_time_us;
    c.timings.log_read_ms = scene.log_read_ms;
    c.timings.conversion_ms = scene.conversion_ms;
    c.timings.partition_ms = static_cast<float>(foveated_.partition_ms);
    c.timings.sampling_ms = static_cast<float>(foveated_.sampling_ms);
    c.timings.encoding_ms = encoding_ms;
    c.voxel_size_m = static_cast<float>(region.voxel_size_m);
    c.eccentricity_lo_deg = static_cast<float>(region.eccentricity_lo_deg);
    c.eccentricity_hi_deg = static_cast<float>(region.eccentricity_hi_deg);
    c.codec = static_cast<std::uint8_t>(options_.codec);
    c.point_count = static_cast<std::uint32_t>(region.cloud.size());
    out->points += region.cloud.size();
    out->payload_bytes += c.payload.size();
  }
  return Status::Ok();
}

}  // namespace fr
