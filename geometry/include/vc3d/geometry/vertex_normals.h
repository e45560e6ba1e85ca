#pragma once
// Per-vertex normals of a triangle mesh.
#include "vc3d/geometry/types.h"

namespace vc3d::geometry {

/// V x 3 unit vertex normals: the sum of the (unnormalised, so area-weighted) normals of the
/// faces around each vertex, normalised. A vertex with no face of non-zero area gets (0, 0, 0).
/// Orientation follows the faces' winding (counter-clockwise seen from outside: outwards).
/// Throws std::invalid_argument for an invalid mesh (validate).
Points vertex_normals(const TriangleMesh& mesh);

}  // namespace vc3d::geometry
