#pragma once
// Vertex-clustering decimation (Rossignac and Borrel 1993) for showing large meshes in the report:
// vertices are merged per cell of a uniform grid, faces that collapse are dropped.

#include <cstdint>

#include "vc3d/geometry/types.h"

namespace vc3d::report {

/// A copy of `mesh` with at most `max_faces` triangles: the vertices of each cell of a uniform
/// grid over the bounding box are replaced by their mean, triangles with two corners in one cell
/// and duplicate triangles are dropped. The cell size is chosen (a few trials) to come close to
/// `max_faces` from below. A mesh already within the limit is returned unchanged. Throws
/// std::invalid_argument when max_faces < 1.
geometry::TriangleMesh cluster_vertices(const geometry::TriangleMesh& mesh, std::int64_t max_faces);

}  // namespace vc3d::report
