#pragma once
// Marching cubes on a sampled implicit function (Lorensen and Cline 1987) with face-consistent
// cases (the asymptotic decider, Nielson and Hamann 1991), brick by brick: every vertex carries
// the key of the grid edge it lies on, so meshes of bricks weld into one without cracks.

#include <cstdint>
#include <vector>

#include "vc3d/geometry/grid.h"

namespace vc3d::geometry {

/// Options of marching_cubes.
struct MarchingCubesOptions {
  double iso_value = 0.0;         // level set to extract (world units of the field)
  bool mesh_tiles = false;  // also mesh cells with a corner in a tile (outside the narrow band)
                            // or with no corner supported by data: closes large holes, but puts
                            // walls along the band where a scan is open and plates through
                            // isolated outliers
};

/// A mesh of one brick whose vertices carry the key of the grid edge they lie on:
/// key = 3 x (linear index of the edge's lower vertex, x fastest) + axis.
struct GridMesh {
  TriangleMesh mesh;
  std::vector<std::uint64_t> keys;  ///< one per vertex
};

/// Triangulates {x : f(x) = iso_value} in the cells of the field's box (cells whose 8 corners
/// it holds, i.e. first + [0, held() - 1) per axis), skipping, unless options.mesh_tiles, cells
/// with a corner in a tile and cells with no supported corner (sign-only values alone). Triangles are oriented so that their right-hand
/// normal points towards increasing f (outwards for vc3d's MLS, positive outside). A vertex lies
/// on a grid edge at the linear interpolation of the edge's two values, computed from its lower
/// end, so any two boxes holding an edge give it the same position.
/// Throws std::invalid_argument for a grid without cells or a non-finite iso value.
GridMesh marching_cubes_keyed(const SparseGrid& field, const MarchingCubesOptions& options = {});

/// Joins meshes of bricks of one grid: vertices with the same key become one, vertices no face
/// uses are dropped; the output keeps the parts' face order. Throws std::invalid_argument for a
/// part whose keys do not match its vertices.
TriangleMesh weld(const std::vector<GridMesh>& parts);

/// Triangulates the field's box with shared vertices: weld({marching_cubes_keyed(...)}).
TriangleMesh marching_cubes(const SparseGrid& field, const MarchingCubesOptions& options = {});

/// Sum of triangle areas (units^2).
double mesh_area(const TriangleMesh& mesh);

/// Signed enclosed volume (divergence theorem; positive for a closed outward-oriented mesh).
double mesh_signed_volume(const TriangleMesh& mesh);

/// Number of undirected edges not shared by exactly two triangles (0 for a closed manifold mesh).
std::int64_t count_boundary_edges(const TriangleMesh& mesh);

}  // namespace vc3d::geometry
