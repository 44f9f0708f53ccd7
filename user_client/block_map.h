// ClientBlockMap: the client's persistent map in delta map streaming (docs/delta_streaming.md).
// Each delta frame's chunks replace a block (update), drop it (removal) or change nothing
// (heartbeat); the map is what is rendered. A frame that is partial, or whose map_sequence is
// not the one after the last applied, means a frame was lost: the map empties itself and the
// caller asks the server for everything again (ClientSession::RequestMapResync). No I/O.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <vector>

#include "core/point_cloud.h"
#include "user_client/decoder_pool.h"
#include "user_client/render/point_renderer.h"

namespace fr {

class ClientBlockMap {
 public:
  enum class Result {
    kApplied,       // the frame's changes are in the map
    kNeedsResync,   // a frame was lost; the map is empty: request a resync
    kNotAMapFrame,  // a region frame (the map is emptied: the stream is not a delta map now)
    kTooLarge,      // the map would hold more than its bound: emptied (the session must end)
  };
  // `max_points`: the most points the map holds (its memory: about 20 bytes a point). Twice the
  // largest map a server holds (SurfelMapOptions::max_surfels, 4 M).
  explicit ClientBlockMap(std::size_t max_points = 8'000'000) : max_points_(max_points) {}
  // `frame` is consumed (its clouds move into the map).
  Result Apply(DecodedFrame* frame);
  void Clear();

  // One render region per block (its cloud and its level's voxel as the splat size).
  std::vector<gl::RenderRegion> RenderRegions() const;
  std::size_t blocks() const { return blocks_.size(); }
  std::size_t points() const { return points_; }
  std::size_t max_points() const { return max_points_; }
  std::uint32_t last_sequence() const { return last_sequence_; }
  std::uint64_t resyncs() const { return resyncs_; }

  struct Block {
    std::uint8_t level = 0;
    std::uint32_t version = 0;
    float voxel_size_m = 0.0f;
    CaptureSpacing capture_spacing;
    PointCloud cloud;
  };
  const std::map<std::array<std::int32_t, 3>, Block>& map() const { return blocks_; }

 private:
  std::map<std::array<std::int32_t, 3>, Block> blocks_;
  std::size_t max_points_;
  std::size_t points_ = 0;
  std::uint32_t last_sequence_ = 0;  // 0 = nothing applied since the start or a resync
  bool waiting_for_resync_ = false;
  std::uint64_t resyncs_ = 0;
};

}  // namespace fr
