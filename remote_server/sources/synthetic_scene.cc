#include "remote_server/sources/synthetic_scene.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>

#include "core/camera_geometry.h"
#include "core/thread_priority.h"
#include "core/units.h"
#include "core/validate.h"

namespace fr {
namespace {

constexpr double kRoomMin[3] = {-3.0, -2.5, 0.0};
constexpr double kRoomMax[3] = {3.0, 2.5, 2.8};

// Deterministic lattice hash in [0, 1): the basis of the procedural textures.
float Hash3(int x, int y, int z) {
  std::uint32_t h = static_cast<std::uint32_t>(x) * 73856093u ^
                    static_cast<std::uint32_t>(y) * 19349663u ^
                    static_cast<std::uint32_t>(z) * 83492791u;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  return static_cast<float>(h & 0xffffff) * (1.0f / 0x1000000);
}

// Bilinear value noise in [0, 1) at (a, b) / cell on the surface's own plane; `layer` (the
// plane's axis and offset) decorrelates the planes. Every textured surface of the room is an
// axis-aligned plane, so the noise needs two coordinates, not three: half the lattice lookups
// of trilinear noise, in float (foveation_bench BM_SyntheticFrame: shading was 60 % of the
// frame with 3-D noise in double; docs/rendering.md has the before/after).
float PlaneNoise(float a, float b, float cell, int layer) {
  const float qa = a / cell, qb = b / cell;
  const float fa0 = std::floor(qa), fb0 = std::floor(qb);
  const int a0 = static_cast<int>(fa0), b0 = static_cast<int>(fb0);
  const float fa = qa - fa0, fb = qb - fb0;
  const float h00 = Hash3(a0, b0, layer), h10 = Hash3(a0 + 1, b0, layer);
  const float h01 = Hash3(a0, b0 + 1, layer), h11 = Hash3(a0 + 1, b0 + 1, layer);
  const float lo = h00 + fa * (h10 - h00), hi = h01 + fa * (h11 - h01);
  return lo + fb * (hi - lo);
}

// Value noise on the axis-aligned plane with this normal through p.
float SurfaceNoise(const Eigen::Vector3d& p, const Eigen::Vector3d& normal, float cell) {
  const int axis = std::abs(normal.x()) > 0.5 ? 0 : std::abs(normal.y()) > 0.5 ? 1 : 2;
  const int u = axis == 0 ? 1 : 0, v = axis == 2 ? 1 : 2;
  // The layer: the axis and the plane's offset in centimetres (the two faces of a box differ).
  const int layer = axis * 100003 + static_cast<int>(std::lround(p[axis] * 100.0));
  return PlaneNoise(static_cast<float>(p[u]), static_cast<float>(p[v]), cell, layer);
}

// x - period * floor(x / period): in [0, period) for any sign.
double Wrap(double x, double period) { return x - period * std::floor(x / period); }

Rgb8 Scale(const Eigen::Vector3d& c) {
  return {static_cast<std::uint8_t>(std::clamp(c.x(), 0.0, 255.0)),
          static_cast<std::uint8_t>(std::clamp(c.y(), 0.0, 255.0)),
          static_cast<std::uint8_t>(std::clamp(c.z(), 0.0, 255.0))};
}

Eigen::Vector3d ToVec(const Rgb8& c) { return Eigen::Vector3d(c[0], c[1], c[2]); }

// Slab test against an axis-aligned box; returns entry distance and outward normal.
bool IntersectBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& mn,
                  const Eigen::Vector3d& mx, double* t_hit, Eigen::Vector3d* normal) {
  double t_near = -1e30, t_far = 1e30;
  int axis = -1;
  double sign = 0;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12) {
      if (o[a] < mn[a] || o[a] > mx[a]) return false;
      continue;
    }
    double t0 = (mn[a] - o[a]) / d[a], t1 = (mx[a] - o[a]) / d[a];
    double s = -1.0;
    if (t0 > t1) std::swap(t0, t1), s = 1.0;
    if (t0 > t_near) t_near = t0, axis = a, sign = s;
    t_far = std::min(t_far, t1);
    if (t_near > t_far) return false;
  }
  if (t_near <= 1e-9 || axis < 0) return false;
  *t_hit = t_near;
  *normal = Eigen::Vector3d::Zero();
  (*normal)[axis] = sign;
  return true;
}

}  // namespace

StatusOr<SyntheticSceneOptions> SyntheticScene::OptionsForScene(const std::string& name) {
  SyntheticSceneOptions o;
  if (name.empty() || name == "room") return o;
  if (name == "room-static") {
    o.with_ball = false;
    return o;
  }
  return InvalidArgumentError("unknown synthetic scene '" + name + "' (known: room, room-static)");
}

SyntheticScene::SyntheticScene(const SyntheticSceneOptions& options) : options_(options) {
  std::mt19937 rng(options.seed);
  std::uniform_real_distribution<double> jitter(-0.15, 0.15);
  std::uniform_int_distribution<int> tint(-25, 25);
  auto tinted = [&](int r, int g, int b) {
    return Rgb8{static_cast<std::uint8_t>(std::clamp(r + tint(rng), 0, 255)),
                static_cast<std::uint8_t>(std::clamp(g + tint(rng), 0, 255)),
                static_cast<std::uint8_t>(std::clamp(b + tint(rng), 0, 255))};
  };
  const double tx = jitter(rng), ty = jitter(rng);
  // Table: top and four legs, all labelled kTable.
  const Eigen::Vector3d top_min(-0.6 + tx, -0.4 + ty, 0.72), top_max(0.6 + tx, 0.4 + ty, 0.76);
  const Rgb8 wood = tinted(150, 100, 60);
  boxes_.push_back({top_min, top_max, wood, kTable});
  for (int i = 0; i < 4; ++i) {
    const double x = (i & 1) ? top_max.x() - 0.08 : top_min.x() + 0.03;
    const double y = (i & 2) ? top_max.y() - 0.08 : top_min.y() + 0.03;
    boxes_.push_back({Eigen::Vector3d(x, y, 0.0), Eigen::Vector3d(x + 0.05, y + 0.05, 0.72),
                      tinted(70, 50, 35), kTable});
  }
  // Furniture against the walls: a cabinet, a sofa-like block, a shelf and a crate.
  const double j0 = jitter(rng), j1 = jitter(rng), j2 = jitter(rng), j3 = jitter(rng);
  boxes_.push_back({Eigen::Vector3d(2.4, -1.2 + j0, 0.0), Eigen::Vector3d(3.0, 0.0 + j0, 1.1),
                    tinted(60, 90, 150), static_cast<std::uint16_t>(kFirstBox + 0)});
  boxes_.push_back({Eigen::Vector3d(-1.0 + j1, 1.9, 0.0), Eigen::Vector3d(0.8 + j1, 2.5, 0.5),
                    tinted(160, 60, 60), static_cast<std::uint16_t>(kFirstBox + 1)});
  boxes_.push_back({Eigen::Vector3d(-3.0, 0.3 + j2, 0.0), Eigen::Vector3d(-2.6, 1.5 + j2, 1.8),
                    tinted(80, 140, 80), static_cast<std::uint16_t>(kFirstBox + 2)});
  boxes_.push_back({Eigen::Vector3d(1.2 + j3, -2.5, 0.0), Eigen::Vector3d(1.7 + j3, -2.0, 0.45),
                    tinted(200, 170, 60), static_cast<std::uint16_t>(kFirstBox + 3)});
  ball_phase_ = std::uniform_real_distribution<double>(0.0, 2 * kPi)(rng);
  camera_phase_ = std::uniform_real_distribution<double>(0.0, 2 * kPi)(rng);
}

Eigen::Vector3d SyntheticScene::BallCentre(double t) const {
  return Eigen::Vector3d(0.9 * std::sin(0.5 * t + ball_phase_), 0.7 * std::sin(0.8 * t),
                         1.35 + 0.45 * std::sin(1.1 * t + 0.5 * ball_phase_));
}

Eigen::Isometry3d SyntheticScene::CameraPose(double t) const {
  const double a = camera_phase_ + 0.15 * t;
  const Eigen::Vector3d eye(1.7 * std::cos(a), 1.35 * std::sin(a), 1.45 + 0.1 * std::sin(0.7 * t));
  const Eigen::Vector3d target(0.3 * std::cos(0.3 * t), 0.2 * std::sin(0.4 * t), 0.8);
  const Eigen::Vector3d forward = (target - eye).normalized();
  const Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = right;
  T.linear().col(1) = down;
  T.linear().col(2) = forward;
  T.translation() = eye;
  return T;
}

std::optional<SyntheticScene::Hit> SyntheticScene::CastRay(const Eigen::Vector3d& o,
                                                           const Eigen::Vector3d& d,
                                                           double t_s) const {
  return CastRayAmong(o, d, t_s, nullptr);
}

std::optional<SyntheticScene::Hit> SyntheticScene::CastRayAmong(
    const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_s,
    const Candidates* candidates) const {
  Hit best;
  best.distance = 1e30;
  // Room shell from the inside: the wall in the direction of travel on each axis.
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12) continue;
    const double bound = d[a] > 0 ? kRoomMax[a] : kRoomMin[a];
    const double s = (bound - o[a]) / d[a];
    if (s > 1e-9 && s < best.distance) {
      best.distance = s;
      best.normal = Eigen::Vector3d::Zero();
      best.normal[a] = d[a] > 0 ? -1.0 : 1.0;
      best.object = a == 2 ? (d[a] > 0 ? kCeiling : kFloor) : kWall;
    }
  }
  auto try_box = [&](int i) {
    const Box& b = boxes_[i];
    double s;
    Eigen::Vector3d n;
    if (IntersectBox(o, d, b.min, b.max, &s, &n) && s < best.distance) {
      best.distance = s, best.normal = n, best.object = b.id, best.box = i;
    }
  };
  if (candidates == nullptr) {
    for (int i = 0; i < static_cast<int>(boxes_.size()); ++i) try_box(i);
  } else {
    for (int i : candidates->boxes) try_box(i);
  }
  if (options_.with_ball && (candidates == nullptr || candidates->ball)) {
    const Eigen::Vector3d c = BallCentre(t_s);
    const Eigen::Vector3d oc = o - c;
    const double bq = oc.dot(d);
    const double disc = bq * bq - (oc.squaredNorm() - kBallRadiusM * kBallRadiusM);
    if (disc >= 0) {
      const double s = -bq - std::sqrt(disc);
      if (s > 1e-9 && s < best.distance) {
        best.distance = s;
        best.normal = (o + s * d - c).normalized();
        best.object = kBall;
      }
    }
  }
  if (best.object == kNoObject) return std::nullopt;
  best.point = o + best.distance * d;
  return best;
}

Rgb8 SyntheticScene::Shade(const Hit& hit, double t_s) const {
  const Eigen::Vector3d& p = hit.point;
  Eigen::Vector3d albedo(128, 128, 128);
  switch (hit.object) {
    case kFloor: {
      const bool checker =
          (static_cast<int>(std::floor(p.x() / 0.5)) + static_cast<int>(std::floor(p.y() / 0.5))) &
          1;
      albedo = checker ? Eigen::Vector3d(170, 130, 90) : Eigen::Vector3d(115, 80, 50);
      const double plank = Wrap(std::abs(p.y()), 0.125) < 0.006 ? 0.7 : 1.0;
      albedo *= plank * (0.8 + 0.4 * SurfaceNoise(p, hit.normal, 0.07f));
      break;
    }
    case kCeiling:
      albedo = Eigen::Vector3d(225, 225, 215) * (0.9 + 0.1 * SurfaceNoise(p, hit.normal, 0.3f));
      break;
    case kWall: {
      const bool x_wall = std::abs(hit.normal.x()) > 0.5;
      albedo = x_wall ? Eigen::Vector3d(200, 190, 160) : Eigen::Vector3d(170, 190, 200);
      const float stripes =
          0.85f + 0.15f * std::sin(static_cast<float>(x_wall ? p.y() : p.x()) * 18.0f);
      albedo *= stripes * (0.75 + 0.5 * SurfaceNoise(p, hit.normal, 0.12f));
      if (p.z() < 0.12) albedo = Eigen::Vector3d(90, 90, 90);  // skirting board
      break;
    }
    case kBall: {
      const Eigen::Vector3d local = p - BallCentre(t_s);
      const double angle = std::atan2(local.y(), local.x()) + 3.0 * t_s;
      albedo = Wrap(angle, kPi / 3) < kPi / 6 ? Eigen::Vector3d(220, 30, 30)
                                              : Eigen::Vector3d(240, 240, 240);
      break;
    }
    default: {
      if (hit.box >= 0) albedo = ToVec(boxes_[hit.box].albedo);
      albedo *= 0.8 + 0.4 * SurfaceNoise(p, hit.normal, hit.object == kTable ? 0.03f : 0.08f);
      break;
    }
  }
  const Eigen::Vector3d light = Eigen::Vector3d(0.3, 0.5, 1.0).normalized();
  const double lambert = std::max(0.0, hit.normal.dot(light));
  return Scale(albedo * (0.45 + 0.55 * lambert));
}

std::vector<SyntheticScene::Candidates> SyntheticScene::TileCandidates(double t_s,
                                                                       const Eigen::Isometry3d& T,
                                                                       const CameraIntrinsics& k,
                                                                       int* tiles_x) const {
  *tiles_x = (k.width + kTilePx - 1) / kTilePx;
  const int tiles_y = (k.height + kTilePx - 1) / kTilePx;
  const Eigen::Isometry3d T_camera_world = T.inverse();
  // The pixel rectangle (in tiles) a solid with these corners may cover; all tiles when a
  // corner is behind or too near the camera.
  auto tile_rect = [&](const std::array<Eigen::Vector3d, 8>& corners, int* t) {
    double u0 = 1e30, u1 = -1e30, v0 = 1e30, v1 = -1e30;
    for (const auto& c : corners) {
      const Eigen::Vector3d p = T_camera_world * c;
      if (p.z() < 1e-3) {
        t[0] = 0, t[1] = *tiles_x - 1, t[2] = 0, t[3] = tiles_y - 1;
        return;
      }
      const Eigen::Vector2d px = ProjectToPixel(k, p);
      const double u = px.x(), v = px.y();
      u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
    }
    // One pixel of margin for rounding; then clamp to the image.
    auto tile = [](double px, int n) {
      return std::clamp(static_cast<int>(std::floor(px / kTilePx)), 0, n - 1);
    };
    t[0] = tile(u0 - 1, *tiles_x), t[1] = tile(u1 + 1, *tiles_x);
    t[2] = tile(v0 - 1, tiles_y), t[3] = tile(v1 + 1, tiles_y);
    if (u1 + 1 < 0 || v1 + 1 < 0 || u0 - 1 > k.width || v0 - 1 > k.height) t[1] = -1;  // off
  };
  auto box_corners = [](const Eigen::Vector3d& mn, const Eigen::Vector3d& mx) {
    std::array<Eigen::Vector3d, 8> c;
    for (int i = 0; i < 8; ++i)
      c[i] = Eigen::Vector3d(i & 1 ? mx.x() : mn.x(), i & 2 ? mx.y() : mn.y(),
                             i & 4 ? mx.z() : mn.z());
    return c;
  };
  std::vector<Candidates> tiles(static_cast<std::size_t>(*tiles_x) * tiles_y);
  for (auto& c : tiles) c.ball = false;
  int t[4];
  for (int i = 0; i < static_cast<int>(boxes_.size()); ++i) {
    tile_rect(box_corners(boxes_[i].min, boxes_[i].max), t);
    for (int ty = t[2]; ty <= t[3]; ++ty)
      for (int tx = t[0]; tx <= t[1]; ++tx) tiles[ty * *tiles_x + tx].boxes.push_back(i);
  }
  if (options_.with_ball) {
    const Eigen::Vector3d c = BallCentre(t_s), r = Eigen::Vector3d::Constant(kBallRadiusM);
    tile_rect(box_corners(c - r, c + r), t);
    for (int ty = t[2]; ty <= t[3]; ++ty)
      for (int tx = t[0]; tx <= t[1]; ++tx) tiles[ty * *tiles_x + tx].ball = true;
  }
  return tiles;
}

void SyntheticScene::RenderRows(int row_begin, int row_end, double t_s, const Eigen::Isometry3d& T,
                                const CameraIntrinsics& k, const std::vector<Candidates>& tiles,
                                int tiles_x, cv::Mat* rgb, cv::Mat* depth_m,
                                cv::Mat* labels) const {
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Vector3d o = T.translation();
  for (int v = row_begin; v < row_end; ++v) {
    auto* rgb_row = rgb->ptr<cv::Vec3b>(v);
    auto* depth_row = depth_m->ptr<float>(v);
    auto* label_row = labels ? labels->ptr<std::uint16_t>(v) : nullptr;
    const Candidates* tile_row = &tiles[static_cast<std::size_t>(v / kTilePx) * tiles_x];
    for (int u = 0; u < k.width; ++u) {
      const Eigen::Vector3d ray_cam = PixelToNormalised(k, u, v).homogeneous();
      const double norm = ray_cam.norm();
      const Eigen::Vector3d dir = R * (ray_cam / norm);
      const auto hit = CastRayAmong(o, dir, t_s, &tile_row[u / kTilePx]);
      if (!hit) {
        rgb_row[u] = cv::Vec3b(0, 0, 0);
        depth_row[u] = 0.0f;
        if (label_row) label_row[u] = kNoObject;
        continue;
      }
      const Rgb8 c = Shade(*hit, t_s);
      rgb_row[u] = cv::Vec3b(c[0], c[1], c[2]);
      depth_row[u] = static_cast<float>(hit->distance / norm);  // z along the optical axis
      if (label_row) label_row[u] = hit->object;
    }
  }
}

void SyntheticScene::Render(double t_s, const Eigen::Isometry3d& T_world_camera, cv::Mat* rgb,
                            cv::Mat* depth_m, cv::Mat* labels) const {
  Render(t_s, T_world_camera, options_.intrinsics, rgb, depth_m, labels);
}

void SyntheticScene::Render(double t_s, const Eigen::Isometry3d& T_world_camera,
                            const CameraIntrinsics& k, cv::Mat* rgb, cv::Mat* depth_m,
                            cv::Mat* labels) const {
  rgb->create(k.height, k.width, CV_8UC3);
  depth_m->create(k.height, k.width, CV_32FC1);
  if (labels) labels->create(k.height, k.width, CV_16UC1);
  int tiles_x = 0;
  const std::vector<Candidates> tiles = TileCandidates(t_s, T_world_camera, k, &tiles_x);
  RunHalvesOnTwoThreads(k.height, options_.render_nice, [&](int begin, int end) {
    RenderRows(begin, end, t_s, T_world_camera, k, tiles, tiles_x, rgb, depth_m, labels);
  });
}

Status SyntheticSceneOptions::Validate() const {
  FR_RETURN_IF_ERROR(intrinsics.Validate());
  FR_RETURN_IF_ERROR(RequireInRange("synthetic.render_nice", render_nice, 0, 19));
  return RequireInRange("synthetic.rate_hz", rate_hz, 1e-3, 1000.0);
}

}  // namespace fr
