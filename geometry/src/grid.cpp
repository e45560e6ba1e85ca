#include "vc3d/geometry/grid.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace vc3d::geometry {

Grid3 make_grid(const Points& points, int resolution, double margin_fraction) {
  if (points.rows() < 1) throw std::invalid_argument("make_grid: points is empty; expected >= 1 point");
  if (!points.allFinite()) throw std::invalid_argument("make_grid: points has non-finite values");
  return make_grid(points.colwise().minCoeff().transpose(), points.colwise().maxCoeff().transpose(),
                   resolution, margin_fraction);
}

double SparseGrid::interpolate(const Eigen::Vector3d& x) const {
  const Eigen::Vector3d u = (x - grid.origin) / grid.voxel_size;
  const Eigen::Vector3i n = held();
  int i0[3];
  double t[3];
  for (int a = 0; a < 3; ++a) {
    const int lo = first[a], hi = first[a] + n[a] - 1;  // vertex range held on this axis
    const double c = std::clamp(u[a], double(lo), double(std::max(lo, hi)));
    i0[a] = std::max(lo, std::min(int(std::floor(c)), hi - 1));
    t[a] = hi > lo ? c - i0[a] : 0.0;
  }
  double v = 0;
  for (int corner = 0; corner < 8; ++corner) {
    const int dx = corner & 1, dy = (corner >> 1) & 1, dz = (corner >> 2) & 1;
    const double w = (dx ? t[0] : 1 - t[0]) * (dy ? t[1] : 1 - t[1]) * (dz ? t[2] : 1 - t[2]);
    if (w != 0) v += w * at(i0[0] + dx, i0[1] + dy, i0[2] + dz);
  }
  return v;
}

Grid3 make_grid(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int resolution,
                double margin_fraction) {
  if (resolution < 2 || resolution > kMaxResolution)
    throw std::invalid_argument("make_grid: resolution = " + std::to_string(resolution) +
                                "; expected [2, " + std::to_string(kMaxResolution) + "]");
  if (!(margin_fraction >= 0) || margin_fraction > 10)
    throw std::invalid_argument("make_grid: margin_fraction = " + std::to_string(margin_fraction) +
                                "; expected [0, 10]");
  if (!lo.allFinite() || !hi.allFinite() || (hi - lo).minCoeff() < 0)
    throw std::invalid_argument("make_grid: the bounding box is empty or not finite");
  double longest = (hi - lo).maxCoeff();
  if (!(longest > 0)) longest = std::max(1e-3, 1e-3 * lo.cwiseAbs().maxCoeff());
  const double margin = margin_fraction * longest;
  Grid3 grid;
  grid.voxel_size = (longest + 2 * margin) / resolution;
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  for (int a = 0; a < 3; ++a) {
    const double side = (hi[a] - lo[a]) + 2 * margin;
    grid.cells[a] = std::max(1, std::min(resolution, int(std::ceil(side / grid.voxel_size - 1e-9))));
    grid.origin[a] = centre[a] - 0.5 * grid.cells[a] * grid.voxel_size;
  }
  return grid;
}

}  // namespace vc3d::geometry
