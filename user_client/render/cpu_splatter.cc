#include "user_client/render/cpu_splatter.h"

#include "user_client/render/view_culler.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace fr::gl {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
// Blend weights fall from 1 at a disc's centre to 0.1 at its rim.
constexpr float kRimWeightDrop = 0.9f;
// Discs within 2·radius + 1 % of the depth of a pixel's nearest one are one surface.
constexpr float kBlendRadii = 2.0f, kBlendDepthFraction = 0.01f;
// Strips of rows rasterised in parallel: more than workers, so that the strips with the scene's
// dense part do not leave the others idle; the split depends on the height only.
constexpr std::size_t kStrips = 32;
// Chunks of points projected and binned in parallel.
constexpr std::size_t kPointChunks = 16;

// The per-pixel kernels, four pixels at a time (GCC / Clang vector extensions: SSE2 on x86-64,
// NEON on ARM). Every row of a disc walks its whole box in blocks of four with the circle test
// as a lane mask, so a disc's rows all take the same number of steps and the branches are
// predicted; the per-row spans of a circle (a square root and a loop of varying length per row)
// cost more than twice as much (render_bench BM_CpuSplatter, docs/rendering.md). A block never
// starts past the disc's box; its lanes beyond the box fail the box test and write back what
// they read, and a block that would run past the row's end is done pixel by pixel (the next row
// may be another worker's).
using F4 = float __attribute__((vector_size(16)));
using I4 = std::int32_t __attribute__((vector_size(16)));

inline F4 Load(const float* p) {
  F4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline I4 Load(const std::uint32_t* p) {
  I4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void Store(float* p, F4 v) { std::memcpy(p, &v, sizeof v); }
inline void Store(std::uint32_t* p, I4 v) { std::memcpy(p, &v, sizeof v); }
inline F4 Splat(float v) { return F4{v, v, v, v}; }
inline I4 SplatI(std::int32_t v) { return I4{v, v, v, v}; }
inline F4 Select(I4 mask, F4 a, F4 b) {
  return reinterpret_cast<F4>((reinterpret_cast<I4>(a) & mask) | (reinterpret_cast<I4>(b) & ~mask));
}

// Visibility on row `y` of disc `d`: each pixel inside it keeps d's depth and colour where d is
// nearer than what the pixel holds.
template <typename Disc>
inline void VisibilityRow(const Disc& d, int y, int width, float* depth, std::uint32_t* colour) {
  const float dy = static_cast<float>(y) - d.cy;
  const F4 rem = Splat(d.r2 - dy * dy), z = Splat(d.depth);
  const I4 c = SplatI(static_cast<std::int32_t>(d.rgba)), last = SplatI(d.x1);
  const I4 lane = {0, 1, 2, 3};
  F4 dx = Splat(static_cast<float>(d.x0) - d.cx) + F4{0.0f, 1.0f, 2.0f, 3.0f};
  for (int x = d.x0; x <= d.x1; x += 4, dx += 4.0f) {
    if (x + 3 >= width) {
      for (int k = x; k <= d.x1; ++k) {
        const float e = static_cast<float>(k) - d.cx;
        if (e * e <= d.r2 - dy * dy && d.depth < depth[k]) depth[k] = d.depth, colour[k] = d.rgba;
      }
      return;
    }
    const F4 held = Load(depth + x);
    const I4 win = (dx * dx <= rem) & (SplatI(x) + lane <= last) & (z < held);
    Store(depth + x, Select(win, z, held));
    Store(colour + x, (c & win) | (Load(colour + x) & ~win));
  }
}

// The blend's accumulators of one row: colour and weight sums per pixel, one plane each (four
// pixels are then four contiguous lanes of every plane).
struct AccumRow {
  float *r, *g, *b, *w;
};

// Visibility and blending in one pass, on row `y` of disc `d`: a pixel inside it that holds
// nothing within d's tolerance behind d (its depth > d.depth + tolerance: d is a nearer surface)
// restarts its accumulators with d; one whose depth is within the tolerance of d's adds d's
// colour (and 1) with the weight 1 − drop·(distance / radius)²; one holding a surface nearer
// than d's tolerance ignores it. The pixel's depth is the nearest accepted. (A surface is the set
// of discs within the tolerance of the nearest so far: the two-pass rule — visibility, then
// accumulation against the final nearest — but for discs of one surface drawn farthest first,
// which keep a share they would lose by at most the tolerance.)
template <typename Disc>
inline void BlendRow(const Disc& d, int y, int width, float drop, float* depth, AccumRow acc) {
  const float dy = static_cast<float>(y) - d.cy;
  const float base = 1.0f - drop * d.inv_r2 * dy * dy, tolerance = d.depth - d.blend_floor;
  const float cr = static_cast<float>(d.rgba & 0xFF), cg = static_cast<float>((d.rgba >> 8) & 0xFF),
              cb = static_cast<float>((d.rgba >> 16) & 0xFF);
  const F4 rem = Splat(d.r2 - dy * dy), z = Splat(d.depth);
  const F4 behind = Splat(d.depth + tolerance), front = Splat(d.blend_floor);
  const I4 last = SplatI(d.x1), lane = {0, 1, 2, 3};
  const F4 fall = Splat(drop * d.inv_r2), one = Splat(1.0f), zero = Splat(0.0f);
  F4 dx = Splat(static_cast<float>(d.x0) - d.cx) + F4{0.0f, 1.0f, 2.0f, 3.0f};
  for (int x = d.x0; x <= d.x1; x += 4, dx += 4.0f) {
    if (x + 3 >= width) {
      for (int k = x; k <= d.x1; ++k) {
        const float e = static_cast<float>(k) - d.cx;
        if (e * e > d.r2 - dy * dy || depth[k] < d.blend_floor) continue;
        const float keep = depth[k] > d.depth + tolerance ? 0.0f : 1.0f;
        const float wt = base - drop * d.inv_r2 * e * e;
        acc.r[k] = keep * acc.r[k] + wt * cr, acc.g[k] = keep * acc.g[k] + wt * cg;
        acc.b[k] = keep * acc.b[k] + wt * cb, acc.w[k] = keep * acc.w[k] + wt;
        depth[k] = std::min(depth[k], d.depth);
      }
      return;
    }
    const F4 held = Load(depth + x);
    const I4 in = (dx * dx <= rem) & (SplatI(x) + lane <= last);
    const I4 accept = in & (held >= front);
    const F4 wt = Select(accept, Splat(base) - fall * dx * dx, zero);
    const F4 keep = Select(in & (held > behind), zero, one);
    Store(depth + x, Select(accept & (z < held), z, held));
    Store(acc.r + x, keep * Load(acc.r + x) + wt * cr);
    Store(acc.g + x, keep * Load(acc.g + x) + wt * cg);
    Store(acc.b + x, keep * Load(acc.b + x) + wt * cb);
    Store(acc.w + x, keep * Load(acc.w + x) + wt);
  }
}

// Columns [x0, x1] of a row: each pixel with a weight takes its accumulated colour over its
// weight; the accumulators are cleared for the next frame.
inline void Normalise(int x0, int x1, int width, AccumRow acc, std::uint32_t* rgba) {
  const F4 zero = Splat(0.0f), half = Splat(0.5f);
  const I4 alpha = SplatI(static_cast<std::int32_t>(0xFF000000u));
  int x = x0;
  for (; x + 3 <= x1 && x + 3 < width; x += 4) {
    const F4 wt = Load(acc.w + x);
    const I4 drawn = wt > zero;
    const F4 inv = Select(drawn, Splat(1.0f) / Select(drawn, wt, Splat(1.0f)), zero);
    const I4 r = __builtin_convertvector(Load(acc.r + x) * inv + half, I4);
    const I4 g = __builtin_convertvector(Load(acc.g + x) * inv + half, I4);
    const I4 b = __builtin_convertvector(Load(acc.b + x) * inv + half, I4);
    const I4 c = r | (g << 8) | (b << 16) | alpha;
    Store(rgba + x, (c & drawn) | (Load(rgba + x) & ~drawn));
    Store(acc.r + x, zero), Store(acc.g + x, zero), Store(acc.b + x, zero), Store(acc.w + x, zero);
  }
  for (; x <= x1; ++x) {
    if (!(acc.w[x] > 0.0f)) continue;
    const float inv = 1.0f / acc.w[x];
    rgba[x] = static_cast<std::uint32_t>(acc.r[x] * inv + 0.5f) |
              static_cast<std::uint32_t>(acc.g[x] * inv + 0.5f) << 8 |
              static_cast<std::uint32_t>(acc.b[x] * inv + 0.5f) << 16 | 0xFF000000u;
    acc.r[x] = acc.g[x] = acc.b[x] = acc.w[x] = 0.0f;
  }
}

}  // namespace

void CpuSplatter::Draw(const std::vector<SplatVertex>& points, std::size_t count,
                       const std::vector<EyeView>& eyes, int width, int height, float px_per_unit,
                       const SplatStyle& style, const std::array<float, 3>& background) {
  const bool resized = width != width_ || height != height_;
  width_ = width, height_ = height;
  const std::size_t w = static_cast<std::size_t>(width);
  const std::size_t pixels = w * static_cast<std::size_t>(height);
  const bool resized_buffers = rgba_.size() != pixels;
  rgba_.resize(pixels);
  depth_.resize(pixels);
  if (style.blend && (resized || accum_.size() != 4 * pixels)) accum_.assign(4 * pixels, 0.0f);
  auto byte = [](float c) { return static_cast<std::uint32_t>(std::lround(c * 255.0f)); };
  const std::uint32_t clear =
      byte(background[0]) | byte(background[1]) << 8 | byte(background[2]) << 16 | 0xFF000000u;
  count = std::min(count, points.size());
  const std::size_t strips = std::min<std::size_t>(kStrips, static_cast<std::size_t>(height));
  const std::size_t strip_rows = (static_cast<std::size_t>(height) + strips - 1) / strips;
  // Only what the last frame drew needs clearing when the size and background are the same
  // (the scene often covers a small part of a headset's view).
  const bool whole = resized || resized_buffers || clear != cleared_to_;
  if (whole) dirty_ = {{0, 0, width, height}};
  cleared_to_ = clear;
  for (const Viewport& r : dirty_) {
    pool_.RunChunks(static_cast<std::size_t>(r.height), strips,
                    [&](std::size_t, std::size_t begin, std::size_t end) {
                      for (std::size_t y = r.y + begin; y < r.y + end; ++y) {
                        const std::size_t row = y * w + static_cast<std::size_t>(r.x);
                        std::fill(rgba_.begin() + row, rgba_.begin() + row + r.width, clear);
                        std::fill(depth_.begin() + row, depth_.begin() + row + r.width, kInf);
                      }
                    });
  }
  discs_.resize(count);
  const float max_r = 0.5f * kMaxSplatPx;
  std::vector<Viewport> drawn;  // per eye, the rectangle its discs touch
  for (const EyeView& eye : eyes) {
    const Eigen::Matrix4f clip_from_world = eye.proj * eye.view;
    const float half_w = 0.5f * eye.width, half_h = 0.5f * eye.height;
    // 1. Each point's disc on this eye, and how many discs touch each strip (in parallel over
    // chunks of points; per chunk its own counts, so that the bins keep the points' order).
    const std::size_t chunks = std::min<std::size_t>(kPointChunks, std::max<std::size_t>(1, count));
    chunk_counts_.assign(chunks * strips, 0);
    chunk_bounds_.assign(chunks, {eye.x + eye.width, eye.height, -1, -1});
    const int rows_per_strip = static_cast<int>(strip_rows);
    pool_.RunChunks(count, chunks, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
      // Counted and bounded on the stack, stored once: chunks side by side in memory would share
      // cache lines between the workers.
      std::uint32_t counts[kStrips] = {};
      Bounds b = chunk_bounds_[chunk];
      for (std::size_t i = begin; i < end; ++i) {
        const SplatVertex& v = points[i];
        Disc& d = discs_[i];
        d.x0 = 1, d.x1 = 0;
        const Eigen::Vector4f c = clip_from_world * Eigen::Vector3f(v.x, v.y, v.z).homogeneous();
        // GL discards a point whose centre is outside; a non-finite one (a broken payload)
        // would make the integer conversions below undefined.
        if (!c.allFinite() || !InClipVolume(c)) continue;
        const float depth = std::max(c.w(), 0.01f);  // −z_eye, as the vertex shader
        float r = v.radius_m * px_per_unit / depth;
        if (!(r >= kMinSplatRadiusPx)) r = kMinSplatRadiusPx;  // and a NaN radius
        r = std::min(r, max_r);
        const float inv_w = 1.0f / c.w();
        d.cx = eye.x + (c.x() * inv_w + 1.0f) * half_w - 0.5f;
        d.cy = (c.y() * inv_w + 1.0f) * half_h - 0.5f;
        const int x0 = std::max(eye.x, static_cast<int>(std::ceil(d.cx - r)));
        const int x1 = std::min(eye.x + eye.width - 1, static_cast<int>(std::floor(d.cx + r)));
        const int y0 = std::max(0, static_cast<int>(std::ceil(d.cy - r)));
        const int y1 = std::min(eye.height - 1, static_cast<int>(std::floor(d.cy + r)));
        if (x0 > x1 || y0 > y1) continue;
        d.x0 = static_cast<std::int16_t>(x0), d.x1 = static_cast<std::int16_t>(x1);
        d.y0 = static_cast<std::int16_t>(y0), d.y1 = static_cast<std::int16_t>(y1);
        d.r2 = r * r;
        d.inv_r2 = 1.0f / d.r2;
        d.depth = depth;
        const float radius_m = r * depth / px_per_unit;
        d.blend_floor = depth - (kBlendRadii * radius_m + kBlendDepthFraction * depth);
        d.rgba = v.r | static_cast<std::uint32_t>(v.g) << 8 |
                 static_cast<std::uint32_t>(v.b) << 16 | 0xFF000000u;
        for (int s = y0 / rows_per_strip; s <= y1 / rows_per_strip; ++s) ++counts[s];
        b.x0 = std::min(b.x0, x0), b.y0 = std::min(b.y0, y0);
        b.x1 = std::max(b.x1, x1), b.y1 = std::max(b.y1, y1);
      }
      std::copy(counts, counts + strips, chunk_counts_.begin() + chunk * strips);
      chunk_bounds_[chunk] = b;
    });
    // 2. The bins: each strip's discs, chunk after chunk, so in the points' order.
    strip_begin_.assign(strips + 1, 0);
    for (std::size_t s = 0; s < strips; ++s) {
      std::uint32_t n = 0;
      for (std::size_t k = 0; k < chunks; ++k) n += chunk_counts_[k * strips + s];
      strip_begin_[s + 1] = strip_begin_[s] + n;
    }
    chunk_offsets_.resize(chunks * strips);
    for (std::size_t s = 0; s < strips; ++s) {
      std::uint32_t at = strip_begin_[s];
      for (std::size_t k = 0; k < chunks; ++k) {
        chunk_offsets_[k * strips + s] = at;
        at += chunk_counts_[k * strips + s];
      }
    }
    binned_.resize(strip_begin_[strips]);
    pool_.RunChunks(count, chunks, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
      std::uint32_t at[kStrips];
      std::copy(chunk_offsets_.begin() + chunk * strips,
                chunk_offsets_.begin() + (chunk + 1) * strips, at);
      for (std::size_t i = begin; i < end; ++i) {
        const Disc& d = discs_[i];
        if (d.x0 > d.x1) continue;
        for (int s = d.y0 / rows_per_strip; s <= d.y1 / rows_per_strip; ++s) {
          binned_[at[s]++] = static_cast<std::uint32_t>(i);
        }
      }
    });
    Bounds all{eye.x + eye.width, eye.height, -1, -1};
    for (const Bounds& b : chunk_bounds_) {
      all.x0 = std::min(all.x0, b.x0), all.y0 = std::min(all.y0, b.y0);
      all.x1 = std::max(all.x1, b.x1), all.y1 = std::max(all.y1, b.y1);
    }
    if (all.x1 < all.x0) continue;  // nothing of this eye is drawn
    drawn.push_back({all.x0, all.y0, all.x1 - all.x0 + 1, all.y1 - all.y0 + 1});
    // 3. Visibility: the strips in parallel; in each, its discs in order with a less-than depth
    // test, the nearest disc's colour kept (written as selects, which vectorise).
    auto strip_rows_of = [&](std::size_t s, int* row0, int* row1) {
      *row0 = static_cast<int>(s * strip_rows);
      *row1 = std::min(height, static_cast<int>((s + 1) * strip_rows)) - 1;
    };
    const bool blend = style.blend;
    pool_.RunChunks(strips, strips, [&](std::size_t, std::size_t s_begin, std::size_t s_end) {
      for (std::size_t s = s_begin; s < s_end; ++s) {
        int row0, row1;
        strip_rows_of(s, &row0, &row1);
        for (std::uint32_t k = strip_begin_[s]; k < strip_begin_[s + 1]; ++k) {
          const Disc d = discs_[binned_[k]];  // a copy: the pixel stores cannot change it
          for (int y = std::max<int>(d.y0, row0); y <= std::min<int>(d.y1, row1); ++y) {
            const std::size_t row = static_cast<std::size_t>(y) * w;
            if (blend) {
              BlendRow(d, y, width, kRimWeightDrop, depth_.data() + row,
                       {accum_.data() + row, accum_.data() + pixels + row,
                        accum_.data() + 2 * pixels + row, accum_.data() + 3 * pixels + row});
            } else {
              VisibilityRow(d, y, width, depth_.data() + row, rgba_.data() + row);
            }
          }
        }
        if (!blend) continue;
        // Each drawn pixel's colour from its accumulator, which is cleared for the next frame.
        for (int y = std::max(all.y0, row0); y <= std::min(all.y1, row1); ++y) {
          const std::size_t row = static_cast<std::size_t>(y) * w;
          Normalise(all.x0, all.x1, width,
                    {accum_.data() + row, accum_.data() + pixels + row,
                     accum_.data() + 2 * pixels + row, accum_.data() + 3 * pixels + row},
                    rgba_.data() + row);
        }
      }
    });
  }
  filled_ = filler_.Fill(style.fill, width, height, drawn, rgba_.data(), depth_.data());
  dirty_ = std::move(drawn);
}

}  // namespace fr::gl
