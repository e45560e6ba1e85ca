// Per-cell accumulation of points (a hash map from cell key to running sums). Written here: PCL's
// VoxelGrid filter needs the whole cloud in memory and sums in float; this one takes chunks of a
// stream, sums in double in input order and keeps single points exactly.
#include "vc3d/geometry/point_bins.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unordered_map>

namespace vc3d::geometry {

namespace {
constexpr std::int64_t kAxisCells = std::int64_t(1) << 21;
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
  std::vector<double> sum_p, sum_n, sum_c;  // 3 per cell
  std::vector<std::int32_t> count;
  std::int64_t input = 0;
  int normals = -1, colours = -1;  // unknown until the first chunk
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
  // Keys first (parallel), then the serial accumulation in input order.
  std::vector<std::uint64_t> keys(std::size_t(chunk.points.rows()));
  bool bad = false;
#pragma omp parallel for schedule(static) reduction(|| : bad)
  for (Eigen::Index i = 0; i < chunk.points.rows(); ++i) {
    try {
      keys[std::size_t(i)] = cell_key(chunk.points.row(i).transpose(), s.origin, s.cell);
    } catch (const std::invalid_argument&) {
      bad = true;
    }
  }
  if (bad) {
    for (Eigen::Index i = 0; i < chunk.points.rows(); ++i)
      cell_key(chunk.points.row(i).transpose(), s.origin, s.cell);  // throws with the message
  }
  for (Eigen::Index i = 0; i < chunk.points.rows(); ++i) {
    const auto [it, inserted] = s.slot.try_emplace(keys[std::size_t(i)], std::uint32_t(s.keys.size()));
    const std::size_t c = it->second;
    if (inserted) {
      s.keys.push_back(it->first);
      s.sum_p.insert(s.sum_p.end(), 3, 0.0);
      if (has_n) s.sum_n.insert(s.sum_n.end(), 3, 0.0);
      if (has_c) s.sum_c.insert(s.sum_c.end(), 3, 0.0);
      s.count.push_back(0);
    }
    for (int a = 0; a < 3; ++a) {
      s.sum_p[3 * c + a] += chunk.points(i, a);
      if (has_n) s.sum_n[3 * c + a] += chunk.normals(i, a);
      if (has_c) s.sum_c[3 * c + a] += chunk.colours(i, a);
    }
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
      const Eigen::Vector3d n(s.sum_n[3 * c], s.sum_n[3 * c + 1], s.sum_n[3 * c + 2]);
      if (!(n.norm() > kMinMeanNormal * s.count[c])) {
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
    for (int a = 0; a < 3; ++a) out.cloud.points(r, a) = k == 1 ? s.sum_p[3 * c + a] : s.sum_p[3 * c + a] / k;
    if (has_n) {
      const Eigen::Vector3d n(s.sum_n[3 * c], s.sum_n[3 * c + 1], s.sum_n[3 * c + 2]);
      out.cloud.normals.row(r) = (k == 1 ? n : Eigen::Vector3d(n / n.norm())).transpose();
    }
    if (has_c)
      for (int a = 0; a < 3; ++a) out.cloud.colours(r, a) = s.sum_c[3 * c + a] / k;
  }
  return out;
}

}  // namespace vc3d::geometry
