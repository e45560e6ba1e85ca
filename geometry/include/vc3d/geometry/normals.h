#pragma once
// Normal estimation and orientation for point clouds that come without normals.

#include "vc3d/geometry/types.h"

namespace vc3d::geometry {

/// Options of estimate_normals.
struct NormalEstimationOptions {
  int k = 16;             // neighbours of the PCA plane fit (PCL NormalEstimationOMP)
  int orientation_k = 12; // neighbours of the orientation graph (CGAL mst_orient_normals)
};

/// Returns N x 3 unit normals: PCA of the k nearest neighbours (PCL's NormalEstimationOMP), then
/// propagated along a minimum spanning tree of the k-neighbour graph weighted by 1 - |n_i . n_j|
/// (Hoppe et al. 1992, CGAL's mst_orient_normals), which starts from the highest point with an
/// upward normal, so a closed object's normals point outwards. Points the orientation could not
/// reach keep their PCA normal, flipped away from the centroid.
/// Throws std::invalid_argument for fewer than 3 points, non-finite points, or k out of [3, 200].
Points estimate_normals(const Points& points, const NormalEstimationOptions& options = {});

}  // namespace vc3d::geometry
