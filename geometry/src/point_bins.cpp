// Per-cell accumulation of points (a hash map from cell key to running sums). Written here: PCL's
// VoxelGrid filter needs the whole cloud in memory and sums in float, in input order; this one
// takes chunks of a stream and sums positions and normals in fixed point, so the representatives
// are the same whatever order the points arrive in (what lets processes exchange points).
#include "vc3d/geometry/point_bins.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <unordered_map>

namespace vc3d::geometry {

namespace {
constexpr std::int64_t kAxisCells = std::int64_t(1) << 21;
// Fixed-point units: a position within its cell in 2^-31 of the cell size, a unit normal's
// component in 2^-30. With at most 2^31 - 1 points per cell the int64 sums cannot overflow.
constexpr double kPositionUnits = double(std::int64_t(1) << 31);
constexpr double kNormalUnits = double(std::int64_t(1) << 30);
}

std::uint64_t cell_key(const Eigen::Vector3d& x, const Eigen::Vector3d& origin, double cell_size) {
  std::uint64_t key = 0;
  for (int a = 2; a >= 0; --a) {
    const double u = std::floor((x[a] - origin[a]) / cell_size);
    if (!(u >= 0 && u < double(kAxisCells)))
      throw std::invalid_argument("cell_key: point coordinate " + std::to_string(x[a]) + " on axis " +
                                  std::to_string(a) + " lies outside the lattice [" +
                                  std::to_string(origin[a]) + ", " +
                                  std::to_string(origin[a] + double(kAxisCells) * cell_size) + ")");
    key = (key << 21) | std::uint64_t(u);
  }
  return key;
}

struct PointBins::State {
  Eigen::Vector3d origin;
  double cell = 1;
  std::unordered_map<std::uint64_t, std::uint32_t> slot;  // cell key -> index in the sums
  std::vector<std::uint64_t> keys;
  std::vector<std::int64_t> sum_p, sum_n;  // 3 per cell, fixed point (see kPositionUnits)
  std::vector<double> sum_c;               // 3 per cell
  std::vector<double> first_p, first_n;    // 3 per cell: its first point, kept when it stays alone
  std::vector<std::int32_t> count;
  std::int64_t input = 0;
  int normals = -1, colours = -1;  // unknown until the first chunk

  // Lower corner of the cell `key`.
  Eigen::Vector3d corner(std::uint64_t key) const {
    Eigen::Vector3d x;
    for (int a = 0; a < 3; ++a) x[a] = origin[a] + double((key >> (21 * a)) & std::uint64_t(kAxisCells - 1)) * cell;
    return x;
  }
  Eigen::Vector3d mean_normal_sum(std::size_t c) const {
    return Eigen::Vector3d(double(sum_n[3 * c]), double(sum_n[3 * c + 1]), double(sum_n[3 * c + 2])) / kNormalUnits;
  }
};

PointBins::PointBins(const Eigen::Vector3d& origin, double cell_size) : state_(std::make_unique<State>()) {
  if (!(cell_size > 0) || !std::isfinite(cell_size))
    throw std::invalid_argument("PointBins: cell_size = " + std::to_string(cell_size) +
                                "; expected a positive finite length");
  if (!origin.allFinite()) throw std::invalid_argument("PointBins: origin is not finite");
  state_->origin = origin;
  state_->cell = cell_size;
}

PointBins::~PointBins() = default;
PointBins::PointBins(PointBins&&) noexcept = default;
PointBins& PointBins::operator=(PointBins&&) noexcept = default;

std::int64_t PointBins::cells() const { return std::int64_t(state_->keys.size()); }

void PointBins::add(const PointCloud& chunk) {
  State& s = *state_;
  validate(chunk, "PointBins::add: chunk");
  const int has_n = chunk.has_normals(), has_c = chunk.has_colours();
  if (chunk.points.rows() == 0) return;
  if (s.normals < 0) {
    s.normals = has_n;
    s.colours = has_c;
  } else if (s.normals != has_n || s.colours != has_c) {
    throw std::invalid_argument("PointBins::add: a chunk " + std::string(has_n ? "has" : "lacks") +
                                " normals or colours unlike the chunks before it");
  }
  // Keys and fixed-point values first (parallel), then the serial accumulation.
  const std::size_t m = std::size_t(chunk.points.rows());
  std::vector<std::uint64_t> keys(m);
  std::vector<std::int64_t> qp(3 * m), qn(has_n ? 3 * m : 0);
  bool bad = false;
#pragma omp parallel for schedule(static) reduction(|| : bad)
  for (Eigen::Index i = 0; i < chunk.points.rows(); ++i) {
    const std::size_t j = std::size_t(i);
    try {
      keys[j] = cell_key(chunk.points.row(i).transpose(), s.origin, s.cell);
    } catch (const std::invalid_argument&) {
      bad = true;
      continue;
    }
    const Eigen::Vector3d corner = s.corner(keys[j]);
    for (int a = 0; a < 3; ++a) qp[3 * j + a] = std::llround((chunk.points(i, a) - corner[a]) / s.cell * kPositionUnits);
    if (has_n) {
      // Each normal counts as a unit vector (a zero normal adds nothing).
      const Eigen::Vector3d n = chunk.normals.row(i).transpose();
      const double length = n.norm();
      for (int a = 0; a < 3; ++a) qn[3 * j + a] = length > 0 ? std::llround(n[a] / length * kNormalUnits) : 0;
    }
  }
  if (bad) {
    for (Eigen::Index i = 0; i < chunk.points.rows(); ++i)
      cell_key(chunk.points.row(i).transpose(), s.origin, s.cell);  // throws with the message
  }
  for (std::size_t i = 0; i < m; ++i) {
    const auto [it, inserted] = s.slot.try_emplace(keys[i], std::uint32_t(s.keys.size()));
    const std::size_t c = it->second;
    if (inserted) {
      s.keys.push_back(keys[i]);
      s.sum_p.insert(s.sum_p.end(), 3, 0);
      for (int a = 0; a < 3; ++a) s.first_p.push_back(chunk.points(Eigen::Index(i), a));
      if (has_n) {
        s.sum_n.insert(s.sum_n.end(), 3, 0);
        for (int a = 0; a < 3; ++a) s.first_n.push_back(chunk.normals(Eigen::Index(i), a));
      }
      if (has_c) s.sum_c.insert(s.sum_c.end(), 3, 0.0);
      s.count.push_back(0);
    }
    if (s.count[c] == std::numeric_limits<std::int32_t>::max())
      throw std::invalid_argument("PointBins::add: more than 2^31 - 1 points in one cell; expected fewer (a smaller cell)");
    for (int a = 0; a < 3; ++a) s.sum_p[3 * c + a] += qp[3 * i + a];
    if (has_n)
      for (int a = 0; a < 3; ++a) s.sum_n[3 * c + a] += qn[3 * i + a];
    if (has_c)
      for (int a = 0; a < 3; ++a) s.sum_c[3 * c + a] += chunk.colours(Eigen::Index(i), a);
    ++s.count[c];
  }
  s.input += chunk.points.rows();
}

BinnedCloud PointBins::representatives() const {
  const State& s = *state_;
  std::vector<std::uint32_t> order(s.keys.size());
  for (std::size_t c = 0; c < order.size(); ++c) order[c] = std::uint32_t(c);
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return s.keys[a] < s.keys[b]; });
  const bool has_n = s.normals == 1, has_c = s.colours == 1;
  // A cell whose normals cancel (|mean normal| below this) has no orientation: it is dropped.
  constexpr double kMinMeanNormal = 1e-3;
  std::vector<std::uint32_t> kept;
  kept.reserve(order.size());
  BinnedCloud out;
  for (const std::uint32_t c : order) {
    if (has_n) {
      if (!(s.mean_normal_sum(c).norm() > kMinMeanNormal * s.count[c])) {
        ++out.dropped_normals;
        out.dropped_keys.push_back(s.keys[c]);
        continue;
      }
    }
    kept.push_back(c);
  }
  const Eigen::Index m = Eigen::Index(kept.size());
  out.cloud.points.resize(m, 3);
  if (has_n) out.cloud.normals.resize(m, 3);
  if (has_c) out.cloud.colours.resize(m, 3);
  out.counts.resize(kept.size());
  out.keys.resize(kept.size());
  out.input_points = s.input;
#pragma omp parallel for schedule(static)
  for (Eigen::Index r = 0; r < m; ++r) {
    const std::uint32_t c = kept[std::size_t(r)];
    const double k = s.count[c];
    out.counts[std::size_t(r)] = s.count[c];
    out.keys[std::size_t(r)] = s.keys[c];
    const Eigen::Vector3d corner = s.corner(s.keys[c]);
    for (int a = 0; a < 3; ++a)
      out.cloud.points(r, a) =
          k == 1 ? s.first_p[3 * c + a] : corner[a] + double(s.sum_p[3 * c + a]) / k / kPositionUnits * s.cell;
    if (has_n) {
      const Eigen::Vector3d n = s.mean_normal_sum(c);
      for (int a = 0; a < 3; ++a) out.cloud.normals(r, a) = k == 1 ? s.first_n[3 * c + a] : n[a] / n.norm();
    }
    if (has_c)
      for (int a = 0; a < 3; ++a) out.cloud.colours(r, a) = s.sum_c[3 * c + a] / k;
  }
  return out;
}

}  // namespace vc3d::geometry
