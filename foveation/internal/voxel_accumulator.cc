#include "foveation/internal/voxel_accumulator.h"

#include <cmath>

namespace fr::foveation::internal {
namespace {

constexpr std::uint64_t kAxisMask = (1ull << 21) - 1;

std::uint64_t Mix(std::uint64_t k) {
  k ^= k >> 33;
  k *= 0xff51afd7ed558ccdull;
  k ^= k >> 33;
  return k;
}

}  // namespace

void VoxelAccumulator::Reset(double size_m, const Eigen::Vector3f& origin_m,
                             std::size_t expected_points, bool with_normals, bool with_radii) {
  for (std::uint32_t s : slot_of_) slots_[s] = 0;
  keys_.clear();
  slot_of_.clear();
  sum_position_.clear();
  sum_colour_.clear();
  sum_normal_.clear();
  sum_radius_.clear();
  count_.clear();
  last_key_ = ~0ull;
  last_index_ = ~0u;
  inv_size_ = static_cast<float>(1.0 / size_m);
  origin_ = origin_m;
  with_normals_ = with_normals;
  with_radii_ = with_radii;
  std::size_t capacity = 1024;
  while (capacity < 2 * expected_points) capacity <<= 1;
  if (capacity > slots_.size()) {
    slots_.assign(capacity, 0);
  }
  mask_ = slots_.size() - 1;
}

std::uint64_t VoxelAccumulator::KeyOf(const Eigen::Vector3f& p) const {
  // Truncation equals floor for the non-negative offsets from the grid origin, and unlike
  // std::floor it needs no libm call on baseline x86-64 (no SSE4.1 roundss).
  const Eigen::Vector3f q = ((p - origin_) * inv_size_).cwiseMax(0.0f);
  const auto ix = static_cast<std::uint64_t>(q.x()) & kAxisMask;
  const auto iy = static_cast<std::uint64_t>(q.y()) & kAxisMask;
  const auto iz = static_cast<std::uint64_t>(q.z()) & kAxisMask;
  return ix | (iy << 21) | (iz << 42);
}

std::uint32_t VoxelAccumulator::FindOrInsert(std::uint64_t key) {
  // Neighbouring pixels usually share a voxel: skip the probe for a repeat of the last key.
  if (key == last_key_ && last_index_ < keys_.size()) return last_index_;
  std::uint64_t s = Mix(key) & mask_;
  while (true) {
    const std::uint32_t v = slots_[s];
    if (v == 0) break;
    if (keys_[v - 1] == key) {
      last_key_ = key;
      last_index_ = v - 1;
      return v - 1;
    }
    s = (s + 1) & mask_;
  }
  const auto index = static_cast<std::uint32_t>(keys_.size());
  last_key_ = key;
  last_index_ = index;
  slots_[s] = index + 1;
  keys_.push_back(key);
  slot_of_.push_back(static_cast<std::uint32_t>(s));
  sum_position_.emplace_back(Eigen::Vector3d::Zero());
  sum_colour_.push_back({0, 0, 0});
  if (with_normals_) sum_normal_.emplace_back(Eigen::Vector3f::Zero());
  if (with_radii_) sum_radius_.push_back(0.0f);
  count_.push_back(0);
  return index;
}

void VoxelAccumulator::Add(const PointCloud& cloud, std::uint32_t i) {
  const Eigen::Vector3f& p = cloud.positions[i];
  const std::uint32_t v = FindOrInsert(KeyOf(p));
  sum_position_[v] += p.cast<double>();
  const Rgb8& c = cloud.colours_rgb[i];
  sum_colour_[v][0] += c[0];
  sum_colour_[v][1] += c[1];
  sum_colour_[v][2] += c[2];
  if (with_normals_) sum_normal_[v] += cloud.normals[i];
  if (with_radii_) sum_radius_[v] += cloud.radii_m[i];
  ++count_[v];
}

void VoxelAccumulator::Merge(const VoxelAccumulator& other) {
  for (std::size_t j = 0; j < other.keys_.size(); ++j) {
    const std::uint32_t v = FindOrInsert(other.keys_[j]);
    sum_position_[v] += other.sum_position_[j];
    for (int c = 0; c < 3; ++c) sum_colour_[v][c] += other.sum_colour_[j][c];
    if (with_normals_) sum_normal_[v] += other.sum_normal_[j];
    if (with_radii_) sum_radius_[v] += other.sum_radius_[j];
    count_[v] += other.count_[j];
  }
}

void VoxelAccumulator::Emit(PointCloud* out) const {
  const std::size_t n = keys_.size();
  out->positions.reserve(out->positions.size() + n);
  out->colours_rgb.reserve(out->colours_rgb.size() + n);
  for (std::size_t v = 0; v < n; ++v) {
    const double inv = 1.0 / count_[v];
    out->positions.emplace_back((sum_position_[v] * inv).cast<float>());
    const std::uint32_t half = count_[v] / 2;  // round to nearest
    out->colours_rgb.push_back({static_cast<std::uint8_t>((sum_colour_[v][0] + half) / count_[v]),
                                static_cast<std::uint8_t>((sum_colour_[v][1] + half) / count_[v]),
                                static_cast<std::uint8_t>((sum_colour_[v][2] + half) / count_[v])});
    if (with_normals_) {
      const Eigen::Vector3f m = sum_normal_[v];
      const float len = m.norm();
      out->normals.push_back(len > 0.0f ? Eigen::Vector3f(m / len) : Eigen::Vector3f::UnitZ());
    }
    if (with_radii_) out->radii_m.push_back(static_cast<float>(sum_radius_[v] * inv));
  }
}

}  // namespace fr::foveation::internal
