#pragma once
// Internal: the per-library entry points of reconstruct_reference (one translation unit each).
#include "vc3d/geometry/reference_reconstruction.h"

namespace vc3d::geometry::detail {
TriangleMesh cgal_poisson(const PointCloud& cloud, const ReferenceOptions& options);
TriangleMesh pcl_reference(const PointCloud& cloud, ReferenceMethod method, const ReferenceOptions& options);
}  // namespace vc3d::geometry::detail
