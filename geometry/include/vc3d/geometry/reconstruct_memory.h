#pragma once
// Working-memory estimate of a reconstruction (reconstruct.h), so that an input and options that
// cannot fit are refused before the work starts (vc3d/common/memory_budget.h), instead of the
// process being killed in the middle of the MLS bricks or of a reference library.
//
// The MLS path never allocates resolution^3 values: its memory is
//   - the points MLS keeps (the input, or for the binned path at most one representative per
//     occupied cell), each with its normal, its three offset constraints and the kd-trees over
//     them;
//   - one brick at a time: the block table of brick_cells^3 cells (the whole grid for the CGAL
//     mesher) and the values of its narrow-band blocks;
//   - the output mesh, whose triangles are bounded twice: by the grid (a surface of at most
//     kSurfaceTrianglesPerArea x the square of the resolution triangles, as much as a sphere
//     filling the grid) and by the narrow band (each kept point's band holds a disc of radius
//     band_voxels + block_size voxels, about 2 pi (band_voxels + block_size)^2 triangles);
//     the smaller counts.
// Before the file is read only the point count is known, so the number of occupied cells of the
// binned path is taken from the surface assumption (the points sample a surface, whose cells the
// grid bound gives); once the representatives are known, reconstruct passes their count
// (kept_points) and the estimate is exact in that term. The reference methods are estimated
// per input point (and, for PCL's Poisson, per octree node at its depth). Each constant is
// measured with /usr/bin/time on the tools (reconstruct_memory.cpp says how). Units: bytes.

#include <cstdint>

#include "vc3d/common/memory_budget.h"
#include "vc3d/geometry/reconstruct.h"

namespace vc3d::geometry {

/// Output triangles per squared resolution that the grid bound allows: a sphere filling the grid
/// (diameter 0.91 x resolution inside the 5% margins) has an area of 2.6 x resolution^2 voxel
/// faces, which marching cubes meshes into about 3 triangles each, 7.8 x resolution^2; the
/// course bunny measures 5.6 at resolutions 128 to 512.
inline constexpr double kSurfaceTrianglesPerArea = 8.0;

/// The estimated output triangles of MLS on `kept_points` points at options.resolution: the
/// smaller of the grid bound and the narrow band's (see above).
double estimate_mls_triangles(const ReconstructOptions& options, std::int64_t kept_points);

/// Peak bytes of reconstruct_file (or reconstruct) on an input of `points` points, with normals
/// or not: `kept_points` is the number of points MLS keeps when known (the input's, or the
/// representatives' after binning), or -1 to take it from the surface assumption above. `what`
/// is left empty for the caller to name its option. Throws std::invalid_argument for bad
/// options or points < 0.
common::MemoryEstimate estimate_reconstruct_memory(const ReconstructOptions& options, std::int64_t points,
                                                   bool has_normals, std::int64_t kept_points = -1);

/// Throws vc3d::InputError when estimate_reconstruct_memory exceeds the available memory, naming
/// the options that drive it ("resolution = 4096, brick_cells = 2048 on 500 points"). What
/// reconstruct and reconstruct_file check before their costly stages; tools call it before
/// they write anything.
void require_reconstruct_memory(const ReconstructOptions& options, std::int64_t points, bool has_normals,
                                std::int64_t kept_points = -1);

}  // namespace vc3d::geometry
