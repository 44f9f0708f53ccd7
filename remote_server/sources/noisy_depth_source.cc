#include "remote_server/sources/noisy_depth_source.h"

#include <utility>

#include "core/thread_priority.h"

namespace fr {

NoisyDepthSource::NoisyDepthSource(std::unique_ptr<RgbdSource> inner, std::uint64_t seed,
                                   DepthNoiseOptions options)
    : inner_(std::move(inner)), seed_(seed), options_(options) {}

StatusOr<RgbdFrame> NoisyDepthSource::ReadFrame(std::int64_t index) {
  FR_ASSIGN_OR_RETURN(RgbdFrame f, inner_->ReadFrame(index));
  // Two threads, as the synthetic source makes its noise (BM_StructuredLightNoise: the model
  // costs more than reading the frame).
  cv::Mat noisy(f.depth_m.size(), CV_32FC1);
  RunHalvesOnTwoThreads(f.depth_m.rows, /*nice=*/0, [&](int begin, int end) {
    ApplyStructuredLightNoiseToRows(f.depth_m, f.intrinsics, options_, seed_, f.index, begin, end,
                                    &noisy);
  });
  f.depth_m = noisy;
  return f;
}

}  // namespace fr
