#include "user_client/render/gap_fill.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace fr::gl {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr std::size_t kStrips = 16;  // more than workers: the scene's rows cost more

// A neighbour's depth below this makes it nearer than a pixel at `z` (+inf: anything drawn).
inline float NearerThan(float z, const GapFillOptions& o) {
  return (z - o.absolute_tolerance_m) / (1.0f + o.relative_tolerance);
}

// Four lanes at a time (GCC / Clang vector extensions: SSE2 on x86-64, NEON on ARM); the
// detection pass is most of the fill's cost (render_bench BM_CpuSplatter, docs/rendering.md).
using F4 = float __attribute__((vector_size(16)));
using I4 = std::int32_t __attribute__((vector_size(16)));
inline F4 Load(const float* p) {
  F4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline F4 Splat(float v) { return F4{v, v, v, v}; }
inline F4 Select(I4 mask, F4 a, F4 b) {
  return reinterpret_cast<F4>((reinterpret_cast<I4>(a) & mask) | (reinterpret_cast<I4>(b) & ~mask));
}
inline F4 Min(F4 a, F4 b) { return Select(a < b, a, b); }
inline F4 Max(F4 a, F4 b) { return Select(a > b, a, b); }

}  // namespace

std::size_t GapFiller::Fill(const GapFillOptions& o, int width, int height,
                            const std::vector<Viewport>& viewports, std::uint32_t* rgba,
                            float* depth) {
  const int g = o.max_gap_px;
  if (g <= 0 || width <= 0 || height <= 0) return 0;
  const std::size_t w = static_cast<std::size_t>(width);
  gap_.resize(w * static_cast<std::size_t>(height));
  std::size_t total = 0;
  for (const Viewport& vp : viewports) {
    const int y_begin = std::max(0, vp.y), y_end = std::min(height, vp.y + vp.height);
    const std::size_t x0 = static_cast<std::size_t>(std::max(0, vp.x));
    const std::size_t x1 = static_cast<std::size_t>(std::min(width, vp.x + vp.width));
    if (y_begin >= y_end || x0 >= x1) continue;
    const std::size_t rows = static_cast<std::size_t>(y_end - y_begin);
    const std::size_t strips = std::min<std::size_t>(kStrips, rows);
    auto run = [&](const ParallelExecutor::ChunkFn& fn) {
      if (pool_ != nullptr) {
        pool_->RunChunks(rows, strips, fn);
      } else {
        fn(0, 0, rows);
      }
    };
    // 1. Gap pixels: the nearest depth within g on each side along the row (the row padded with
    // g empty pixels each side) and the column (rows beyond the image read as empty), against
    // the pixel's own; four pixels at a time.
    run([&](std::size_t, std::size_t begin, std::size_t end) {
      const std::size_t n = x1 - x0;
      const std::size_t gs = static_cast<std::size_t>(g);
      std::vector<float> padded(n + 2 * gs + 4, kInf), empty(n + 4, kInf);
      std::vector<const float*> above(gs), below(gs);
      for (std::size_t r = begin; r < end; ++r) {
        const std::size_t y = static_cast<std::size_t>(y_begin) + r;
        const float* row = depth + y * w + x0;
        std::copy(row, row + n, padded.begin() + gs);
        for (std::size_t k = 1; k <= gs; ++k) {
          above[k - 1] = y >= k ? depth + (y - k) * w + x0 : empty.data();
          below[k - 1] =
              y + k < static_cast<std::size_t>(height) ? depth + (y + k) * w + x0 : empty.data();
        }
        std::uint8_t* gap = gap_.data() + y * w + x0;
        std::size_t x = 0;
        for (; x + 4 <= n; x += 4) {
          F4 up = Splat(kInf), down = up, left = up, right = up;
          for (std::size_t k = 0; k < gs; ++k) {
            up = Min(up, Load(above[k] + x));
            down = Min(down, Load(below[k] + x));
            left = Min(left, Load(padded.data() + gs + x - (k + 1)));
            right = Min(right, Load(padded.data() + gs + x + (k + 1)));
          }
          const F4 own = Load(row + x);
          const F4 t = (own - o.absolute_tolerance_m) / (1.0f + o.relative_tolerance);
          const I4 is_gap = (Max(left, right) < t) | (Max(up, down) < t);
          for (int i = 0; i < 4; ++i) gap[x + i] = static_cast<std::uint8_t>(is_gap[i] & 1);
        }
        for (; x < n; ++x) {
          float up = kInf, down = kInf, left = kInf, right = kInf;
          for (std::size_t k = 0; k < gs; ++k) {
            up = std::min(up, above[k][x]), down = std::min(down, below[k][x]);
            left = std::min(left, padded[gs + x - (k + 1)]);
            right = std::min(right, padded[gs + x + (k + 1)]);
          }
          const float t = NearerThan(row[x], o);
          gap[x] = (std::max(left, right) < t) || (std::max(up, down) < t);
        }
      }
    });
    // 2. Each gap pixel from the nearest surface around it. Only pixels that are no gap are read
    // and only gap pixels written, so the strips do not race. (A window reaches at most g rows
    // or columns past the viewport's edge, where nothing is a gap: gap_ is cleared there.)
    std::vector<std::size_t> filled(strips, 0);
    run([&](std::size_t chunk, std::size_t begin, std::size_t end) {
      for (std::size_t r = begin; r < end; ++r) {
        const int y = y_begin + static_cast<int>(r);
        for (int x = static_cast<int>(x0); x < static_cast<int>(x1); ++x) {
          const std::size_t i = static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x);
          if (!gap_[i]) continue;
          for (int k = 1; k <= g; ++k) {
            const int ya = std::max(y_begin, y - k), yb = std::min(y_end - 1, y + k);
            const int xa = std::max(static_cast<int>(x0), x - k);
            const int xb = std::min(static_cast<int>(x1) - 1, x + k);
            float front = kInf;
            for (int yy = ya; yy <= yb; ++yy)
              for (int xx = xa; xx <= xb; ++xx) {
                const std::size_t m = static_cast<std::size_t>(yy) * w + xx;
                if (!gap_[m]) front = std::min(front, depth[m]);
              }
            if (front == kInf) continue;
            const float limit = front * (1.0f + o.relative_tolerance) + o.absolute_tolerance_m;
            float sum_w = 0, sum_z = 0, sum_c[3] = {0, 0, 0};
            for (int yy = ya; yy <= yb; ++yy)
              for (int xx = xa; xx <= xb; ++xx) {
                const std::size_t m = static_cast<std::size_t>(yy) * w + xx;
                if (gap_[m] || !(depth[m] <= limit)) continue;
                const float dx = static_cast<float>(xx - x), dy = static_cast<float>(yy - y);
                const float wt = 1.0f / (dx * dx + dy * dy);
                sum_w += wt;
                sum_z += wt * depth[m];
                for (int ch = 0; ch < 3; ++ch) sum_c[ch] += wt * ((rgba[m] >> (8 * ch)) & 0xFF);
              }
            std::uint32_t c = 0xFF000000u;
            for (int ch = 0; ch < 3; ++ch) {
              c |= static_cast<std::uint32_t>(std::lround(sum_c[ch] / sum_w)) << (8 * ch);
            }
            rgba[i] = c;
            depth[i] = sum_z / sum_w;
            ++filled[chunk];
            break;
          }
        }
      }
    });
    for (std::size_t f : filled) total += f;
  }
  return total;
}

}  // namespace fr::gl
