#include "remote_server/reconstruction/surfel_map.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/camera_geometry.h"
#include "core/hot_path_math.h"
#include "core/units.h"
#include "core/validate.h"

namespace fr::recon {
namespace {

constexpr float kSqrt2 = 1.41421356f;
constexpr int kPrefetchAhead = 8;  // pixels
// Surfels nearer the camera than this are not projected: no depth sensor sees them, and their
// image coordinates would leave the range RoundToInt converts.
constexpr float kNearPlaneM = 0.01f;

float Luma(const Rgb8& c) { return (0.299f * c[0] + 0.587f * c[1] + 0.114f * c[2]) / 255.0f; }

// Work is split into a fixed number of chunks (independent of the core count, so the results
// are too), pulled by free workers.
constexpr std::size_t kChunks = 16;

void ForChunks(ParallelExecutor* pool, std::size_t n, const ParallelExecutor::ChunkFn& fn) {
  if (pool != nullptr) {
    pool->RunChunks(n, kChunks, fn);
  } else {
    for (std::size_t c = 0; c < std::min(kChunks, n); ++c)
      fn(c, n * c / std::min(kChunks, n), n * (c + 1) / std::min(kChunks, n));
  }
}

// Projecting the map into an image in two parallel passes. (1) Every surfel is projected once,
// in chunks of the surfel array, and its record filed under each band of image rows its
// footprint reaches. (2) Each band is drawn by one worker from its records, chunk after chunk,
// so no pixel is written by two threads and every pixel sees the surfels in array order, as a
// serial loop would (the depth test's ties resolve the same way). Before, each of two workers
// projected every surfel and drew half the rows: the projection was done twice and the half
// with more of the scene left the other core idle (reconstruction_bench BM_PredictStable:
// 17.1 ms wall for 10.8 ms of the caller's CPU).
template <typename Record>
class BandedProjection {
 public:
  // Empties the bins for an image of `rows` rows and `surfels` surfels; their memory is kept:
  // allocating them afresh per call cost a fault per page (pvm_irq_enable 11.7 % and memmove
  // 6.7 % of BM_PredictStable in perf).
  void Reset(int rows, std::size_t surfels) {
    rows_ = rows;
    band_rows_ = (rows + static_cast<int>(kChunks) - 1) / static_cast<int>(kChunks);
    chunks_ = std::max<std::size_t>(1, std::min(kChunks, surfels));
    bins_.resize(kChunks * kChunks);
    for (auto& bin : bins_) bin.clear();
  }

  // project(i, file) files the record of surfel i with file(first_row, last_row, record).
  template <typename ProjectFn>
  void Project(ParallelExecutor* pool, std::size_t surfels, ProjectFn project) {
    ForChunks(pool, surfels, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
      const auto file = [&](int first_row, int last_row, const Record& r) {
        const int b0 = std::max(0, first_row) / band_rows_;
        const int b1 = std::min(rows_ - 1, last_row) / band_rows_;
        for (int b = b0; b <= b1; ++b)
          bins_[chunk * kChunks + static_cast<std::size_t>(b)].push_back(r);
      };
      for (std::size_t i = begin; i < end; ++i) project(i, file);
    });
  }

  // draw(row_begin, row_end, record) for every record of the band, in surfel order.
  template <typename DrawFn>
  void Draw(ParallelExecutor* pool, DrawFn draw) const {
    ForChunks(pool, kChunks, [&](std::size_t, std::size_t band_begin, std::size_t band_end) {
      for (std::size_t b = band_begin; b < band_end; ++b) {
        const int row_begin = std::min(rows_, static_cast<int>(b) * band_rows_);
        const int row_end = std::min(rows_, row_begin + band_rows_);
        for (std::size_t c = 0; c < chunks_; ++c) {
          for (const Record& r : bins_[c * kChunks + b]) draw(row_begin, row_end, r);
        }
      }
    });
  }

 private:
  int rows_ = 0, band_rows_ = 1;
  std::size_t chunks_ = 1;
  std::vector<std::vector<Record>> bins_;  // [chunk * kChunks + band]
};

// Depth test with layers: a surfel clearly in front wins; within `band` of the current one (the
// same surface) the more confident wins. Plain nearest-wins lets fresh, slightly misplaced
// surfels shadow the confirmed surface and biases tracking towards the camera, which then feeds
// back into the map (measured: rotation drift grew tenfold per frame after ~10 frames on the
// synthetic room). An empty pixel holds depth FLT_MAX, which every surfel beats. The current
// winner's confidence is kept per pixel beside its depth: reading it from the surfel array was a
// cache miss per test.
inline bool WinsDepthTest(float z, float confidence, float current_z, float current_confidence,
                          float band) {
  if (z < current_z - band) return true;
  if (z > current_z + band) return false;
  return confidence > current_confidence;
}

}  // namespace

SurfelMap::SurfelMap(const SurfelMapOptions& options, ParallelExecutor* pool)
    : options_(options), pool_(pool) {}

std::size_t SurfelMap::stable_count() const {
  return static_cast<std::size_t>(std::count_if(surfels_.begin(), surfels_.end(),
                                                [&](const Surfel& s) { return IsStable(s); }));
}

void SurfelMap::ProjectIndex(const Eigen::Isometry3f& T_cw, const CameraIntrinsics& k,
                             cv::Mat* index, cv::Mat* depth, cv::Mat* footprint) const {
  footprint->create(k.height, k.width, CV_32FC3);
  index->create(k.height, k.width, CV_32SC1);
  index->setTo(cv::Scalar(-1));
  depth->create(k.height, k.width, CV_32FC1);
  depth->setTo(cv::Scalar(std::numeric_limits<float>::max()));
  const PinholeProjection camera(k);
  const Eigen::Matrix3f R = T_cw.linear();
  const Eigen::Vector3f t = T_cw.translation();
  struct Hit {
    int surfel, u, v;
    float z, pu, pv;
  };
  // Per calling thread, reused (see Reset): a few MB for a map of a few hundred thousand surfels.
  thread_local BandedProjection<Hit> projection;
  projection.Reset(k.height, surfels_.size());
  projection.Project(pool_, surfels_.size(), [&](std::size_t i, const auto& file) {
    const Eigen::Vector3f p = Rotate(R, surfels_[i].position) + t;
    if (p.z() < kNearPlaneM) return;
    const Eigen::Vector2f px = camera.Project(p, 1.0f / p.z());
    const int u = RoundToInt(px.x());
    const int v = RoundToInt(px.y());
    if (u < 0 || v < 0 || u >= k.width || v >= k.height) return;
    file(v, v, Hit{static_cast<int>(i), u, v, p.z(), px.x(), px.y()});
  });
  cv::Mat winner_confidence(k.height, k.width, CV_32FC1, cv::Scalar(0));
  const float band = options_.layer_band_m;
  projection.Draw(pool_, [&](int, int, const Hit& hit) {
    float& d = depth->at<float>(hit.v, hit.u);
    float& c = winner_confidence.at<float>(hit.v, hit.u);
    const float confidence = surfels_[static_cast<std::size_t>(hit.surfel)].confidence;
    if (WinsDepthTest(hit.z, confidence, d, c, band)) {
      d = hit.z;
      c = confidence;
      index->at<int>(hit.v, hit.u) = hit.surfel;
      const float r_px =
          camera.PixelsAt(surfels_[static_cast<std::size_t>(hit.surfel)].radius, hit.z);
      footprint->at<cv::Vec3f>(hit.v, hit.u) = cv::Vec3f(hit.pu, hit.pv, r_px);
    }
  });
}

FuseStats SurfelMap::Fuse(const PyramidLevel& frame, const cv::Mat& rgb,
                          const Eigen::Isometry3f& T_wc, std::int32_t time) {
  FuseStats stats;
  const CameraIntrinsics& k = frame.intrinsics;
  const Eigen::Isometry3f T_cw = T_wc.inverse();
  // The fusion loop below reads a neighbour's depth, centre and radius from these maps, made
  // before any surfel moves: rows fused in parallel then never read a surfel another row is
  // updating, and the result does not depend on the order of the rows.
  cv::Mat index, zbuf, footprint;
  ProjectIndex(T_cw, k, &index, &zbuf, &footprint);

  const PinholeProjection camera(k);
  const float cx = camera.cx, cy = camera.cy;
  const float radial_norm = std::sqrt(cx * cx + cy * cy);
  // The radial weight α = exp(-(gx² + gy²) / 2σ²) is separable, exp(-gx²/2σ²) · exp(-gy²/2σ²):
  // one exponential per column and per row instead of one per pixel.
  const float two_sigma2 = 2.0f * options_.weight_sigma * options_.weight_sigma;
  const auto radial_factor = [&](int x, float centre) {
    const float g = (static_cast<float>(x) - centre) / radial_norm;
    return std::exp(-(g * g) / two_sigma2);
  };
  std::vector<float> alpha_u(static_cast<std::size_t>(k.width)),
      alpha_v(static_cast<std::size_t>(k.height));
  for (int u = 0; u < k.width; ++u) alpha_u[static_cast<std::size_t>(u)] = radial_factor(u, cx);
  for (int v = 0; v < k.height; ++v) alpha_v[static_cast<std::size_t>(v)] = radial_factor(v, cy);
  const float cos_normal = std::cos(DegToRad(options_.association_normal_deg));
  const Eigen::Matrix3f R_wc = T_wc.linear();
  const Eigen::Vector3f t_wc = T_wc.translation();
  // Per row chunk: new surfels are appended in chunk order, as a serial loop would.
  std::vector<std::vector<Surfel>> fresh(kChunks);
  std::vector<std::size_t> fused(kChunks, 0);

  ForChunks(
      pool_, static_cast<std::size_t>(k.height),
      [&](std::size_t w, std::size_t begin, std::size_t end) {
        for (int v = static_cast<int>(begin); v < static_cast<int>(end); ++v) {
          const cv::Vec3f* vert = frame.vertex.ptr<cv::Vec3f>(v);
          const cv::Vec3f* norm = frame.normal.ptr<cv::Vec3f>(v);
          const cv::Vec3b* col = rgb.empty() ? nullptr : rgb.ptr<cv::Vec3b>(v);
          const int* idx = index.ptr<int>(v);
          for (int u = 0; u < k.width; ++u) {
            // The surfels of a row lie anywhere in the map's array: fetching the one a few
            // pixels ahead hides most of the cache miss that dominated this loop in perf (the
            // load of a pixel's surfel and its update were 45 % of the loop's samples).
            if (u + kPrefetchAhead < k.width && idx[u + kPrefetchAhead] >= 0) {
              __builtin_prefetch(&surfels_[static_cast<std::size_t>(idx[u + kPrefetchAhead])], 1);
            }
            const float z = vert[u][2];
            if (z <= 0.0f || (norm[u][0] == 0.0f && norm[u][1] == 0.0f && norm[u][2] == 0.0f))
              continue;
            const Eigen::Vector3f vc(vert[u][0], vert[u][1], z);
            const Eigen::Vector3f nc(norm[u][0], norm[u][1], norm[u][2]);
            const float view_cos =
                std::max(options_.min_view_cosine, std::fabs(nc.dot(vc)) / vc.norm());
            // The pixel's footprint at depth z, widened for oblique views (ElasticFusion's
            // radius).
            const float radius = kSqrt2 * camera.PixelSizeAt(z) / view_cos;
            const float alpha =
                alpha_u[static_cast<std::size_t>(u)] * alpha_v[static_cast<std::size_t>(v)];
            const float tolerance =
                options_.association_depth_m + options_.association_depth_relative * z;
            const Eigen::Vector3f pw = Rotate(R_wc, vc) + t_wc;
            const Eigen::Vector3f nw = Rotate(R_wc, nc);
            const Rgb8 c = col ? Rgb8{col[u][0], col[u][1], col[u][2]} : Rgb8{0, 0, 0};

            const int s = idx[u];
            if (s >= 0) {
              Surfel& sf = surfels_[static_cast<std::size_t>(s)];
              const float sz = zbuf.at<float>(v, u);  // the surfel before this frame
              if (std::fabs(sz - z) < tolerance && sf.normal.dot(nw) > cos_normal) {
                const float w0 = sf.confidence, w1 = alpha, wsum = w0 + w1;
                if (radius <= options_.radius_update_factor * sf.radius) {
                  sf.position = (w0 * sf.position + w1 * pw) / wsum;
                  sf.normal = (w0 * sf.normal + w1 * nw).normalized();
                  for (int ch = 0; ch < 3; ++ch) {
                    sf.colour[ch] = static_cast<std::uint8_t>(
                        RoundToInt((w0 * sf.colour[ch] + w1 * c[ch]) / wsum));
                  }
                  sf.radius = (w0 * sf.radius + w1 * radius) / wsum;
                }
                sf.confidence = wsum;
                sf.last_update = time;
                ++fused[w];
                continue;
              }
              if (sz < z - tolerance) {
                // The model has a surface in front of this measurement along the ray: either
                // an occluder the sensor saw through (noise) or a moved object. Do not add
                // behind it.
                continue;
              }
            }
            // Unmatched: is the pixel covered by the disc of a neighbouring surfel at this
            // depth?
            bool covered = false;
            for (int dv = -1; dv <= 1 && !covered; ++dv) {
              const int vv = v + dv;
              if (vv < 0 || vv >= k.height) continue;
              const int* nidx = index.ptr<int>(vv);
              for (int du = -1; du <= 1 && !covered; ++du) {
                const int uu = u + du;
                if (uu < 0 || uu >= k.width || (du == 0 && dv == 0)) continue;
                const int ns = nidx[uu];
                if (ns < 0) continue;
                if (std::fabs(zbuf.at<float>(vv, uu) - z) >= tolerance) continue;
                const cv::Vec3f& f = footprint.at<cv::Vec3f>(vv, uu);  // centre u, v; radius px
                const float su = f[0] - static_cast<float>(u), sv = f[1] - static_cast<float>(v);
                covered = su * su + sv * sv <= f[2] * f[2];
              }
            }
            if (covered) continue;
            fresh[w].push_back(Surfel{pw, nw, c, alpha, radius, time, time});
          }
        }
      });
  for (std::size_t n : fused) stats.fused += n;

  stats.removed = RemoveUnstable(time);
  std::size_t wanted = 0;
  for (const auto& batch : fresh) wanted += batch.size();
  stats.evicted = MakeRoom(wanted);
  const std::size_t room =
      options_.max_surfels > surfels_.size() ? options_.max_surfels - surfels_.size() : 0;
  for (auto& batch : fresh) {
    const std::size_t take = std::min(room - std::min(room, stats.added), batch.size());
    surfels_.insert(surfels_.end(), batch.begin(),
                    batch.begin() + static_cast<std::ptrdiff_t>(take));
    stats.added += take;
    stats.rejected_full += batch.size() - take;
  }
  return stats;
}

std::size_t SurfelMap::RemoveUnstable(std::int32_t time) {
  const std::size_t before = surfels_.size();
  surfels_.erase(std::remove_if(surfels_.begin(), surfels_.end(),
                                [&](const Surfel& s) {
                                  return !IsStable(s) &&
                                         time - s.init_time > options_.unstable_window;
                                }),
                 surfels_.end());
  return before - surfels_.size();
}

std::size_t SurfelMap::MakeRoom(std::size_t wanted) {
  if (surfels_.size() + wanted <= options_.max_surfels) return 0;
  const std::size_t excess = surfels_.size() + wanted - options_.max_surfels;
  std::vector<std::size_t> unstable;
  for (std::size_t i = 0; i < surfels_.size(); ++i) {
    if (!IsStable(surfels_[i])) unstable.push_back(i);
  }
  const std::size_t n = std::min(excess, unstable.size());
  if (n == 0) return 0;
  std::nth_element(unstable.begin(), unstable.begin() + static_cast<std::ptrdiff_t>(n - 1),
                   unstable.end(), [&](std::size_t a, std::size_t b) {
                     return surfels_[a].last_update < surfels_[b].last_update;
                   });
  std::vector<char> evict(surfels_.size(), 0);
  for (std::size_t i = 0; i < n; ++i) evict[unstable[i]] = 1;
  std::size_t out = 0;
  for (std::size_t i = 0; i < surfels_.size(); ++i) {
    if (!evict[i]) surfels_[out++] = surfels_[i];
  }
  surfels_.resize(out);
  return n;
}

void SurfelMap::Predict(const Eigen::Isometry3f& T_wc, const CameraIntrinsics& k, bool stable_only,
                        int max_splat_px, ModelPrediction* out) const {
  out->intrinsics = k;
  out->vertex.create(k.height, k.width, CV_32FC3);
  out->vertex.setTo(cv::Scalar::all(0));
  out->normal.create(k.height, k.width, CV_32FC3);
  out->normal.setTo(cv::Scalar::all(0));
  out->intensity.create(k.height, k.width, CV_32FC1);
  out->intensity.setTo(cv::Scalar(0));
  out->index.create(k.height, k.width, CV_32SC1);
  out->index.setTo(cv::Scalar(-1));
  cv::Mat zbuf(k.height, k.width, CV_32FC1, cv::Scalar(std::numeric_limits<float>::max()));
  const Eigen::Isometry3f T_cw = T_wc.inverse();
  const Eigen::Matrix3f R = T_cw.linear();
  const Eigen::Vector3f t = T_cw.translation();
  const PinholeProjection camera(k);
  struct Splat {
    int surfel, u0, v0, h;
    Eigen::Vector3f p, n;
  };
  thread_local BandedProjection<Splat> projection;  // per calling thread, reused (see Reset)
  projection.Reset(k.height, surfels_.size());
  projection.Project(pool_, surfels_.size(), [&](std::size_t i, const auto& file) {
    const Surfel& s = surfels_[i];
    if (stable_only && !IsStable(s)) return;
    const Eigen::Vector3f p = Rotate(R, s.position) + t;
    if (p.z() < kNearPlaneM) return;
    const float iz = 1.0f / p.z();
    const Eigen::Vector2f centre = camera.Project(p, iz);
    const int u0 = RoundToInt(centre.x()), v0 = RoundToInt(centre.y());
    const int h = std::min(max_splat_px, static_cast<int>(s.radius * camera.fx / p.z()));
    if (v0 + h < 0 || v0 - h >= k.height || u0 + h < 0 || u0 - h >= k.width) return;
    const Eigen::Vector3f n = Rotate(R, s.normal);
    if (n.dot(p) > 0.0f) return;  // back-facing
    file(v0 - h, v0 + h, Splat{static_cast<int>(i), u0, v0, h, p, n});
  });
  cv::Mat winner_confidence(k.height, k.width, CV_32FC1, cv::Scalar(0));
  const float band = options_.layer_band_m;
  projection.Draw(pool_, [&](int row_begin, int row_end, const Splat& sp) {
    const Surfel& s = surfels_[static_cast<std::size_t>(sp.surfel)];
    const float r2 = s.radius * s.radius, confidence = s.confidence;
    // Copies: the depth and index stores below cannot alias them (nor the camera), so they stay
    // in registers.
    const Eigen::Vector3f p = sp.p, n = sp.n;
    const PinholeProjection cam = camera;
    const float np = n.dot(p);
    const int u_begin = std::max(0, sp.u0 - sp.h), u_last = std::min(k.width - 1, sp.u0 + sp.h);
    for (int v = std::max(row_begin, sp.v0 - sp.h); v <= std::min(row_end - 1, sp.v0 + sp.h); ++v) {
      float* z = zbuf.ptr<float>(v);
      float* zc = winner_confidence.ptr<float>(v);
      int* index = out->index.ptr<int>(v);
      // The pixel's ray (rx, ry, 1) meets the surfel's plane n·x = n·p at depth n·p / n·ray;
      // outside the disc it misses. The surfel's own pixel is always drawn (at p's depth when
      // the disc is seen edge-on).
      const float ry = (static_cast<float>(v) - cam.cy) * cam.inv_fy;
      const float row_denom = n.y() * ry + n.z();
      for (int u = u_begin; u <= u_last; ++u) {
        const float rx = (static_cast<float>(u) - cam.cx) * cam.inv_fx;
        const float denom = n.x() * rx + row_denom;
        const bool own_pixel = u == sp.u0 && v == sp.v0;
        float depth = p.z();
        if (denom < -1e-3f) {
          depth = np / denom;
          const float dx = rx * depth - p.x(), dy = ry * depth - p.y(), dz = depth - p.z();
          if (!own_pixel && dx * dx + dy * dy + dz * dz > r2) continue;
        } else if (!own_pixel) {
          continue;
        }
        if (!WinsDepthTest(depth, confidence, z[u], zc[u], band)) continue;
        z[u] = depth;
        zc[u] = confidence;
        index[u] = sp.surfel;
      }
    }
  });
  // The depth test keeps only the depth and the winner; the maps are filled once per pixel
  // afterwards (every vertex lies on its pixel's ray, x = ray · z), instead of at every overdraw.
  ForChunks(pool_, static_cast<std::size_t>(k.height),
            [&](std::size_t, std::size_t begin, std::size_t end) {
              for (int v = static_cast<int>(begin); v < static_cast<int>(end); ++v) {
                const float* z = zbuf.ptr<float>(v);
                const int* index = out->index.ptr<int>(v);
                cv::Vec3f* vertex = out->vertex.ptr<cv::Vec3f>(v);
                cv::Vec3f* normal = out->normal.ptr<cv::Vec3f>(v);
                float* intensity = out->intensity.ptr<float>(v);
                for (int u = 0; u < k.width; ++u) {
                  if (u + kPrefetchAhead < k.width && index[u + kPrefetchAhead] >= 0) {
                    __builtin_prefetch(
                        &surfels_[static_cast<std::size_t>(index[u + kPrefetchAhead])], 0);
                  }
                  if (index[u] < 0) continue;
                  const Surfel& s = surfels_[static_cast<std::size_t>(index[u])];
                  const Eigen::Vector3f x =
                      camera.Ray(static_cast<float>(u), static_cast<float>(v)) * z[u];
                  const Eigen::Vector3f n = Rotate(R, s.normal);
                  vertex[u] = cv::Vec3f(x.x(), x.y(), x.z());
                  normal[u] = cv::Vec3f(n.x(), n.y(), n.z());
                  intensity[u] = Luma(s.colour);
                }
              }
            });
}

PointCloud SurfelMap::ExtractCloud(bool stable_only) const {
  PointCloud cloud;
  const std::size_t n = stable_only ? stable_count() : surfels_.size();
  cloud.positions.reserve(n);
  cloud.colours_rgb.reserve(n);
  cloud.normals.reserve(n);
  cloud.radii_m.reserve(n);
  for (const Surfel& s : surfels_) {
    if (stable_only && !IsStable(s)) continue;
    cloud.positions.push_back(s.position);
    cloud.colours_rgb.push_back(s.colour);
    cloud.normals.push_back(s.normal);
    cloud.radii_m.push_back(s.radius);
  }
  return cloud;
}

Status SurfelMapOptions::Validate() const {
  FR_RETURN_IF_ERROR(RequirePositive("map.stable_confidence", stable_confidence));
  FR_RETURN_IF_ERROR(RequireInRange("map.unstable_window", unstable_window, 1, 100000));
  FR_RETURN_IF_ERROR(RequireInRange("map.max_surfels", static_cast<double>(max_surfels), 1.0, 1e9));
  FR_RETURN_IF_ERROR(RequireNonNegative("map.association_depth_m", association_depth_m));
  FR_RETURN_IF_ERROR(
      RequireNonNegative("map.association_depth_relative", association_depth_relative));
  FR_RETURN_IF_ERROR(
      RequireInRange("map.association_normal_deg", association_normal_deg, 0.0, 180.0));
  FR_RETURN_IF_ERROR(RequirePositive("map.weight_sigma", weight_sigma));
  FR_RETURN_IF_ERROR(RequirePositive("map.radius_update_factor", radius_update_factor));
  FR_RETURN_IF_ERROR(RequireInRange("map.min_view_cosine", min_view_cosine, 1e-3, 1.0));
  return RequireNonNegative("map.layer_band_m", layer_band_m);
}

}  // namespace fr::recon
