#pragma once
// Marching cubes on a sampled implicit function (Lorensen and Cline 1987), through VTK's flying
// edges (Schroeder, Maynard and Geveci 2015, vtkFlyingEdges3D).

#include "vc3d/geometry/grid.h"

namespace vc3d::geometry {

/// Options of marching_cubes.
struct MarchingCubesOptions {
  double iso_value = 0.0;  // level set to extract (world units of the field)
};

/// Triangulates {x : f(x) = iso_value} of the grid field with shared vertices. Triangles are
/// oriented so that their right-hand normal points towards increasing f (outwards for vc3d's
/// MLS, which is positive outside). Vertices lie on grid edges, in world coordinates.
/// Throws std::invalid_argument for a grid without cells or a non-finite iso value,
/// std::runtime_error when VTK fails.
TriangleMesh marching_cubes(const SparseGrid& field, const MarchingCubesOptions& options = {});

/// Sum of triangle areas (units^2).
double mesh_area(const TriangleMesh& mesh);

/// Signed enclosed volume (divergence theorem; positive for a closed outward-oriented mesh).
double mesh_signed_volume(const TriangleMesh& mesh);

/// Number of undirected edges not shared by exactly two triangles (0 for a closed manifold mesh).
std::int64_t count_boundary_edges(const TriangleMesh& mesh);

}  // namespace vc3d::geometry
