#include "remote_server/reconstruction/surfel_map.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/camera_geometry.h"
#include "core/units.h"
#include "core/validate.h"

namespace fr::recon {
namespace {

constexpr float kSqrt2 = 1.41421356f;

float Luma(const Rgb8& c) { return (0.299f * c[0] + 0.587f * c[1] + 0.114f * c[2]) / 255.0f; }

void RunRows(ParallelExecutor* pool, int rows, const ParallelExecutor::ChunkFn& fn) {
  if (pool != nullptr) {
    pool->Run(static_cast<std::size_t>(rows), fn);
  } else {
    fn(0, 0, static_cast<std::size_t>(rows));
  }
}

}  // namespace

SurfelMap::SurfelMap(const SurfelMapOptions& options, ParallelExecutor* pool)
    : options_(options), pool_(pool) {}

std::size_t SurfelMap::stable_count() const {
  return static_cast<std::size_t>(std::count_if(surfels_.begin(), surfels_.end(),
                                                [&](const Surfel& s) { return IsStable(s); }));
}

// Depth test with layers: a surfel clearly in front wins; within `layer_band_m` of the current
// one (the same surface) the more confident wins. Plain nearest-wins lets fresh, slightly
// misplaced surfels shadow the confirmed surface and biases tracking towards the camera, which
// then feeds back into the map (measured: rotation drift grew tenfold per frame after ~10 frames
// on the synthetic room).
bool SurfelMap::Wins(float z, float confidence, float current_z, int current) const {
  if (current < 0) return true;
  const float band = options_.layer_band_m;
  if (z < current_z - band) return true;
  if (z > current_z + band) return false;
  return confidence > surfels_[static_cast<std::size_t>(current)].confidence;
}

void SurfelMap::ProjectIndex(const Eigen::Isometry3f& T_cw, const CameraIntrinsics& k,
                             cv::Mat* index, cv::Mat* depth) const {
  index->create(k.height, k.width, CV_32SC1);
  index->setTo(cv::Scalar(-1));
  depth->create(k.height, k.width, CV_32FC1);
  depth->setTo(cv::Scalar(std::numeric_limits<float>::max()));
  const PinholeProjection camera(k);
  const Eigen::Matrix3f R = T_cw.linear();
  const Eigen::Vector3f t = T_cw.translation();
  for (std::size_t i = 0; i < surfels_.size(); ++i) {
    const Eigen::Vector3f p = R * surfels_[i].position + t;
    if (p.z() <= 0.0f) continue;
    const Eigen::Vector2f px = camera.Project(p);
    const int u = static_cast<int>(std::lround(px.x()));
    const int v = static_cast<int>(std::lround(px.y()));
    if (u < 0 || v < 0 || u >= k.width || v >= k.height) continue;
    float& d = depth->at<float>(v, u);
    int& current = index->at<int>(v, u);
    if (Wins(p.z(), surfels_[i].confidence, d, current)) {
      d = p.z();
      current = static_cast<int>(i);
    }
  }
}

FuseStats SurfelMap::Fuse(const PyramidLevel& frame, const cv::Mat& rgb,
                          const Eigen::Isometry3f& T_wc, std::int32_t time) {
  FuseStats stats;
  const CameraIntrinsics& k = frame.intrinsics;
  const Eigen::Isometry3f T_cw = T_wc.inverse();
  cv::Mat index, zbuf;
  ProjectIndex(T_cw, k, &index, &zbuf);

  const PinholeProjection camera(k);
  const float cx = camera.cx, cy = camera.cy;
  const float radial_norm = std::sqrt(cx * cx + cy * cy);
  const float cos_normal = std::cos(DegToRad(options_.association_normal_deg));
  const Eigen::Matrix3f R_wc = T_wc.linear(), R_cw = T_cw.linear();
  const Eigen::Vector3f t_wc = T_wc.translation(), t_cw = T_cw.translation();
  const std::size_t workers = pool_ != nullptr ? pool_->workers() : 1;
  std::vector<std::vector<Surfel>> fresh(workers);
  std::vector<std::size_t> fused(workers, 0);

  RunRows(pool_, k.height, [&](std::size_t w, std::size_t begin, std::size_t end) {
    for (int v = static_cast<int>(begin); v < static_cast<int>(end); ++v) {
      const cv::Vec3f* vert = frame.vertex.ptr<cv::Vec3f>(v);
      const cv::Vec3f* norm = frame.normal.ptr<cv::Vec3f>(v);
      const cv::Vec3b* col = rgb.empty() ? nullptr : rgb.ptr<cv::Vec3b>(v);
      const int* idx = index.ptr<int>(v);
      for (int u = 0; u < k.width; ++u) {
        const float z = vert[u][2];
        if (z <= 0.0f || (norm[u][0] == 0.0f && norm[u][1] == 0.0f && norm[u][2] == 0.0f)) continue;
        const Eigen::Vector3f vc(vert[u][0], vert[u][1], z);
        const Eigen::Vector3f nc(norm[u][0], norm[u][1], norm[u][2]);
        const float view_cos =
            std::max(options_.min_view_cosine, std::fabs(nc.dot(vc)) / vc.norm());
        // The pixel's footprint at depth z, widened for oblique views (ElasticFusion's radius).
        const float radius = kSqrt2 * camera.PixelSizeAt(z) / view_cos;
        const float gx = (u - cx) / radial_norm, gy = (v - cy) / radial_norm;
        const float alpha =
            std::exp(-(gx * gx + gy * gy) / (2.0f * options_.weight_sigma * options_.weight_sigma));
        const float tolerance =
            options_.association_depth_m + options_.association_depth_relative * z;
        const Eigen::Vector3f pw = R_wc * vc + t_wc;
        const Eigen::Vector3f nw = R_wc * nc;
        const Rgb8 c = col ? Rgb8{col[u][0], col[u][1], col[u][2]} : Rgb8{0, 0, 0};

        const int s = idx[u];
        if (s >= 0) {
          Surfel& sf = surfels_[static_cast<std::size_t>(s)];
          const float sz = (R_cw * sf.position + t_cw).z();
          if (std::fabs(sz - z) < tolerance && sf.normal.dot(nw) > cos_normal) {
            const float w0 = sf.confidence, w1 = alpha, wsum = w0 + w1;
            if (radius <= options_.radius_update_factor * sf.radius) {
              sf.position = (w0 * sf.position + w1 * pw) / wsum;
              sf.normal = (w0 * sf.normal + w1 * nw).normalized();
              for (int ch = 0; ch < 3; ++ch) {
                sf.colour[ch] = static_cast<std::uint8_t>(
                    std::lround((w0 * sf.colour[ch] + w1 * c[ch]) / wsum));
              }
              sf.radius = (w0 * sf.radius + w1 * radius) / wsum;
            }
            sf.confidence = wsum;
            sf.last_update = time;
            ++fused[w];
            continue;
          }
          if (sz < z - tolerance) {
            // The model has a surface in front of this measurement along the ray: either an
            // occluder the sensor saw through (noise) or a moved object. Do not add behind it.
            continue;
          }
        }
        // Unmatched: is the pixel covered by the disc of a neighbouring surfel at this depth?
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
            const Surfel& nf = surfels_[static_cast<std::size_t>(ns)];
            const Eigen::Vector3f pc = R_cw * nf.position + t_cw;
            if (std::fabs(pc.z() - z) >= tolerance) continue;
            const Eigen::Vector2f offset =
                camera.Project(pc) - Eigen::Vector2f(static_cast<float>(u), static_cast<float>(v));
            const float r_px = camera.PixelsAt(nf.radius, pc.z());
            const float su = offset.x(), sv = offset.y();
            covered = su * su + sv * sv <= r_px * r_px;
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
  // Each worker owns a band of image rows and splats every surfel that reaches it, so no pixel
  // is written by two threads; the projection is repeated per band (cheap next to the splats).
  // Measured on 7-Scenes, 300k surfels, 2 workers: 62 -> 35 ms per prediction.
  const std::size_t workers = pool_ != nullptr ? pool_->workers() : 1;
  RunRows(pool_, static_cast<int>(workers),
          [&](std::size_t, std::size_t band_begin, std::size_t band_end) {
            const int row_begin = static_cast<int>(band_begin * k.height / workers);
            const int row_end = static_cast<int>(band_end * k.height / workers);  // exclusive
            for (std::size_t i = 0; i < surfels_.size(); ++i) {
              const Surfel& s = surfels_[i];
              if (stable_only && !IsStable(s)) continue;
              const Eigen::Vector3f p = R * s.position + t;
              if (p.z() <= 0.0f) continue;
              const Eigen::Vector2f centre = camera.Project(p);
              const int u0 = static_cast<int>(std::lround(centre.x())),
                        v0 = static_cast<int>(std::lround(centre.y()));
              const int h = std::min(max_splat_px, static_cast<int>(s.radius * camera.fx / p.z()));
              if (v0 + h < row_begin || v0 - h >= row_end || u0 + h < 0 || u0 - h >= k.width)
                continue;
              const Eigen::Vector3f n = R * s.normal;
              if (n.dot(p) > 0.0f) continue;  // back-facing
              const float luma = Luma(s.colour);
              for (int v = std::max(row_begin, v0 - h); v <= std::min(row_end - 1, v0 + h); ++v) {
                float* z = zbuf.ptr<float>(v);
                int* index = out->index.ptr<int>(v);
                for (int u = std::max(0, u0 - h); u <= std::min(k.width - 1, u0 + h); ++u) {
                  // The pixel's ray meets the surfel's disc plane at x; outside the disc it misses.
                  Eigen::Vector3f x = p;
                  if (u != u0 || v != v0) {
                    const Eigen::Vector3f ray =
                        camera.Ray(static_cast<float>(u), static_cast<float>(v));
                    const float denom = n.dot(ray);
                    if (denom > -1e-3f) continue;
                    x = ray * (n.dot(p) / denom);
                    if ((x - p).squaredNorm() > s.radius * s.radius) continue;
                  }
                  if (!Wins(x.z(), s.confidence, z[u], index[u])) continue;
                  z[u] = x.z();
                  out->vertex.at<cv::Vec3f>(v, u) = cv::Vec3f(x.x(), x.y(), x.z());
                  out->normal.at<cv::Vec3f>(v, u) = cv::Vec3f(n.x(), n.y(), n.z());
                  out->intensity.at<float>(v, u) = luma;
                  index[u] = static_cast<int>(i);
                }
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
