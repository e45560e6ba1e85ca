#pragma once
// A trained field's surface as a triangle mesh: marching cubes (vc3d::geometry) on the density,
// sampled only in the blocks the occupancy grid marks occupied. Used by `vc3d-nerf export-mesh`
// and its tests.

#include <array>
#include <cstdint>

#include "vc3d/common/memory_budget.h"
#include "vc3d/geometry/types.h"
#include "vc3d/rendering/nerf/fields.h"
#include "vc3d/rendering/nerf/occupancy_grid.h"
#include "vc3d/rendering/nerf/scene_transform.h"

namespace vc3d::tools::nerf {

/// Options of extract_density_mesh().
struct DensityMeshOptions {
  int resolution = 256;      // grid vertices are spaced by the box's longest side / resolution, >= 8
  double threshold = 25.0;   // density level of the surface (1 / field unit), > 0
  int block_size = 8;        // vertices per block side; a block is sampled or skipped whole, >= 2
  std::int64_t chunk = 1 << 16;  // points per density call, >= 1
};

/// The mesh and how much work it took.
struct DensityMesh {
  geometry::TriangleMesh mesh;    // in the capture's frame (to_capture_frame of the field's)
  std::int64_t evaluated = 0;     // density evaluations
  std::int64_t grid_vertices = 0;  // vertices of the whole grid (what a dense pass evaluates)
  std::int64_t open_edges = 0;     // edges of an odd number of triangles (0: closed, watertight)
  std::int64_t nonmanifold_edges = 0;  // edges of 4, 6, ... triangles (sheets touching at an edge)
};

/// Estimated peak bytes extract_density_mesh still has to allocate with these arguments (the
/// model is loaded): 8 bytes per grid vertex of every block it samples (counted exactly, as it
/// selects them from `grid`), the per-block tables, the occupancy grid's dilation and
/// summed-volume table, one chunk of points with the field's activations
/// (rendering::nerf::bytes_per_sample; left out for a field of a type vc3d does not know), and
/// the mesh at up to 16 triangles per resolution^2, at most 4 per sampled vertex (the
/// costs, and their measurement with /usr/bin/time on the shipped lego, in density_mesh.cpp).
/// `what` names --resolution. Throws std::invalid_argument as extract_density_mesh does.
common::MemoryEstimate estimate_density_mesh_memory(const rendering::nerf::RadianceField& field,
                                                    const std::array<double, 6>& aabb,
                                                    const rendering::nerf::OccupancyGrid* grid,
                                                    const DensityMeshOptions& options);

/// Extracts {x : sigma(x) = threshold} from `field` over the box `aabb` (min xyz, max xyz, field
/// frame). The grid covers the box plus one voxel on every side, where the density is taken as
/// zero, so a surface the box cuts is closed on the grid's border. With `grid`,
/// only blocks overlapping an occupied cell or its 26 neighbours are sampled; the others are
/// tiles of density 0, and cells with a tile corner are meshed too, so the surface closes where
/// the occupied region ends. Triangles face outwards (towards lower density). Vertices are mapped
/// to the capture's frame with `transform`. Throws std::invalid_argument for bad options or box,
/// vc3d::InputError when estimate_density_mesh_memory exceeds the available memory (before the
/// field is sampled).
DensityMesh extract_density_mesh(rendering::nerf::RadianceField& field,
                                 const std::array<double, 6>& aabb,
                                 const rendering::nerf::OccupancyGrid* grid,
                                 const rendering::nerf::SceneTransform& transform,
                                 const DensityMeshOptions& options);

}  // namespace vc3d::tools::nerf
