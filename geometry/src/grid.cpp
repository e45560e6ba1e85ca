#include "vc3d/geometry/grid.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace vc3d::geometry {

Grid3 make_grid(const Points& points, int resolution, double margin_fraction) {
  if (points.rows() < 1) throw std::invalid_argument("make_grid: points is empty; expected >= 1 point");
  if (resolution < 2 || resolution > 4096)
    throw std::invalid_argument("make_grid: resolution = " + std::to_string(resolution) +
                                "; expected [2, 4096]");
  if (!(margin_fraction >= 0) || margin_fraction > 10)
    throw std::invalid_argument("make_grid: margin_fraction = " + std::to_string(margin_fraction) +
                                "; expected [0, 10]");
  if (!points.allFinite()) throw std::invalid_argument("make_grid: points has non-finite values");
  const Eigen::Vector3d lo = points.colwise().minCoeff().transpose();
  const Eigen::Vector3d hi = points.colwise().maxCoeff().transpose();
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

double SparseGrid::interpolate(const Eigen::Vector3d& x) const {
  const Eigen::Vector3d u = (x - grid.origin) / grid.voxel_size;
  int i0[3];
  double t[3];
  for (int a = 0; a < 3; ++a) {
    const double c = std::clamp(u[a], 0.0, double(grid.cells[a]));
    i0[a] = std::min(int(std::floor(c)), grid.cells[a] - 1);
    t[a] = c - i0[a];
  }
  double v = 0;
  for (int corner = 0; corner < 8; ++corner) {
    const int dx = corner & 1, dy = (corner >> 1) & 1, dz = (corner >> 2) & 1;
    const double w = (dx ? t[0] : 1 - t[0]) * (dy ? t[1] : 1 - t[1]) * (dz ? t[2] : 1 - t[2]);
    if (w != 0) v += w * at(i0[0] + dx, i0[1] + dy, i0[2] + dz);
  }
  return v;
}

}  // namespace vc3d::geometry
