#include "vc3d/geometry/reconstruct_memory.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace vc3d::geometry {
namespace {

// Costs measured with /usr/bin/time -f %M on `vc3d-reconstruct --threads 2 --set images.size=64`
// (peak RSS; the slope between two runs that differ in one quantity), on the course bunny
// (data/bunny/bunny_3dvc_hw2_normals.ply, 16384 points) and on vc3d-sample-mesh samples of the
// Stanford bunny (bun_zipper.ply) with normals, of 10^5, 10^6 and 4 x 10^6 points.
//
// Per point MLS keeps (the cloud, its outlier test's kd-tree, three offset constraints, the
// MLS kd-trees over them and over the zero constraints, the trimming kd-tree, constraints.ply):
// 10^5 / 10^6 points with bin_voxels 0 at resolution 128 (93,000 triangles each) -> 281 / 836
// MiB: 646 bytes per point.
constexpr double kKeptPointBytes = 646;
// Per point without normals (estimate_normals: its kd-tree, neighbourhoods, orientation): the
// same 10^5 / 10^6 points without their normals -> 353 / 1,587 MiB: 1,437 bytes per point, 791
// more than with normals.
constexpr double kNormalPointBytes = 791;
// Per occupied cell of the binned path, from point_bins.cpp (not separable in a measurement: the
// bins are freed before MLS allocates its peak): the hash node and bucket (about 56 bytes), the
// key, the fixed-point position and normal sums and the first point (104), the count (4), with
// the vectors' growth, then the representative made from them: 300 bytes. For scale, 10^6 / 4 x
// 10^6 points at resolution 512 bin into 470,730 / 632,726 representatives and peak at 576 /
// 669 MiB, below the estimate's 0.98 / 1.09 GiB (the surface assumption's 1,048,576 cells).
constexpr double kBinCellBytes = 300;
// Points read at a time by the streamed passes (reconstruct.cpp's kChunk), as a PointCloud.
constexpr double kChunkBytes = double(1 << 20) * 48;
// Per output triangle (the bricks' keyed parts, the welded mesh with its edge-key map, vertex
// normals, the written file): the course bunny at resolution 256 / 512 / 1024 / 2048 (367,486 /
// 1,451,144 / 3,884,606 / 4,887,009 triangles) -> 268 / 387 / 645 / 766 MiB: 115, 111 and 127
// bytes per triangle between successive runs.
constexpr double kTriangleBytes = 127;
// Evaluated narrow-band vertices per output triangle: 5.2 (resolution 128), 4.7, 4.3, 4.4
// (2048) on the course bunny.
constexpr double kBandVerticesPerTriangle = 5.5;
// Per brick block (block_slot, tile_value, the band flag) and per band vertex (value, support
// flag): mls_implicit.cpp's SparseGrid. Checked on 500 points of a sphere at resolution 4096:
// brick_cells 128 / 2048 / 4096 -> 226 / 1,882 / 13,447 MiB, against 513^3 and 1025^3 blocks x
// 13 bytes = 1,674 and 13,351 MiB.
constexpr double kBlockBytes = 13, kBandVertexBytes = 9;
// CGAL's Poisson (Delaunay refinement, its implicit function, the surface mesher): the course
// bunny / 10^5 points -> 273 / 696 MiB: 5,302 bytes per point.
constexpr double kCgalPoissonPointBytes = 5302;
// PCL's greedy projection: 16384 / 10^5 points -> 238 / 255 MiB: 224 bytes per point.
constexpr double kPclGreedyPointBytes = 224;
// PCL's MLS smoothing, then greedy projection: 242 / 288 MiB: 572 bytes per point.
constexpr double kPclMlsGreedyPointBytes = 572;
// PCL's Poisson: per point, and per unit of its octree's surface, min(4^depth, 4 x points) (the
// octree refines only where there are points: the course bunny's triangles barely grow from
// depth 8 to 10). The course bunny at depth 6 / 8 / 10 -> 243 / 315 / 385 MiB: 1,190 bytes per
// unit of 4^depth between 6 and 8; 10^5 points at depth 10 -> 807 MiB: 5,297 bytes per point
// between 16384 and 10^5 points. The sum is an envelope: it matches the bunny at depth 10 and is
// 1.7 times the measured 10^5 points.
constexpr double kPclPoissonPointBytes = 5297, kPclPoissonNodeBytes = 1190;

double cube(double x) { return x * x * x; }

}  // namespace

double estimate_mls_triangles(const ReconstructOptions& o, std::int64_t kept_points) {
  const double r = o.resolution;
  const double grid_bound = kSurfaceTrianglesPerArea * r * r;
  if (!o.mls.narrow_band) return grid_bound;
  const double reach = o.mls.band_voxels + o.mls.block_size;
  return std::min(grid_bound, double(kept_points) * 2 * M_PI * reach * reach);
}

common::MemoryEstimate estimate_reconstruct_memory(const ReconstructOptions& o, std::int64_t points, bool has_normals,
                                                   std::int64_t kept_points) {
  validate(o);
  if (points < 0) throw std::invalid_argument("estimate_reconstruct_memory: points = " + std::to_string(points) + "; expected >= 0");
  const double n = double(points);
  const double normals = has_normals ? 0.0 : kNormalPointBytes;
  std::ostringstream detail;
  common::MemoryEstimate e;
  if (o.method != SurfaceMethod::mls) {
    // The reference methods read the whole cloud, estimate missing normals, then run the library.
    double per_point = normals, extra = 0;
    switch (o.method) {
      case SurfaceMethod::cgal_poisson: per_point += kCgalPoissonPointBytes; break;
      case SurfaceMethod::pcl_greedy: per_point += kPclGreedyPointBytes; break;
      case SurfaceMethod::pcl_mls_greedy: per_point += kPclMlsGreedyPointBytes; break;
      case SurfaceMethod::pcl_poisson: {
        per_point += kPclPoissonPointBytes;
        const double nodes = std::min(std::pow(4.0, o.reference.pcl_poisson_depth), 4 * n);
        extra = nodes * kPclPoissonNodeBytes;
        detail << "depth " << o.reference.pcl_poisson_depth << ": " << common::format_count(nodes) << " octree surface cells x "
               << common::format_bytes(kPclPoissonNodeBytes) << ", ";
        break;
      }
      case SurfaceMethod::mls: break;
    }
    detail << common::format_count(n) << " points x " << common::format_bytes(per_point) << " for " << to_string(o.method);
    e.bytes = common::saturate_bytes(n * per_point + extra);
    e.detail = detail.str();
    return e;
  }
  // Binning: with the surface assumption the occupied cells are the grid bound's surface cells
  // (two triangles per cell) at the binning cell's side.
  const double r = o.resolution;
  double kept = n, bins = 0;
  bool binned = false;
  if (kept_points >= 0) {
    kept = double(kept_points);
  } else if (o.bin_voxels > 0) {
    const double cells = std::max(1.0, 0.5 * kSurfaceTrianglesPerArea * r * r / (o.bin_voxels * o.bin_voxels));
    if (n >= o.bin_min_points * cells) {
      kept = cells;
      binned = true;
    }
  }
  if (binned) bins = kept * kBinCellBytes;  // freed before the count is known (kept_points)
  const double triangles = estimate_mls_triangles(o, std::int64_t(kept));
  double brick = 0;
  if (o.mesher == Mesher::cgal) {
    // mls_implicit_grid over the whole grid: every block of it, and the band of the whole mesh.
    const double blocks = cube(std::ceil((r + 1) / o.mls.block_size));
    brick = blocks * kBlockBytes + kBandVerticesPerTriangle * triangles * kBandVertexBytes;
  } else {
    const double c = std::min<double>(o.brick_cells, r);
    const double blocks = cube(std::ceil((c + 1) / o.mls.block_size));
    const double band = std::min(cube(c + 1), kBandVerticesPerTriangle * std::min(triangles, kSurfaceTrianglesPerArea * c * c));
    brick = blocks * kBlockBytes + band * kBandVertexBytes;
  }
  const double chunk = std::min(n, double(1 << 20)) / double(1 << 20) * kChunkBytes;
  const double bytes = chunk + bins + kept * (kKeptPointBytes + normals) + brick + triangles * kTriangleBytes;
  detail << common::format_count(kept) << (binned ? " representatives (the surface's cells, assumed)" : " points") << " x "
         << common::format_bytes(kKeptPointBytes + normals) << ", a brick of "
         << common::format_count(std::min<double>(o.mesher == Mesher::cgal ? r : o.brick_cells, r)) << "^3 cells "
         << common::format_bytes(brick) << ", about " << common::format_count(triangles) << " triangles x "
         << common::format_bytes(kTriangleBytes);
  e.bytes = common::saturate_bytes(bytes);
  e.detail = detail.str();
  return e;
}

void require_reconstruct_memory(const ReconstructOptions& o, std::int64_t points, bool has_normals,
                                std::int64_t kept_points) {
  common::MemoryEstimate e = estimate_reconstruct_memory(o, points, has_normals, kept_points);
  std::ostringstream what;
  if (o.method == SurfaceMethod::mls)
    what << "resolution = " << o.resolution << ", brick_cells = " << o.brick_cells << " on " << common::format_count(double(points))
         << " points";
  else if (o.method == SurfaceMethod::pcl_poisson)
    what << "method pcl-poisson, reference.pcl_poisson_depth = " << o.reference.pcl_poisson_depth << " on "
         << common::format_count(double(points)) << " points";
  else
    what << "method " << to_string(o.method) << " on " << common::format_count(double(points)) << " points";
  e.what = what.str();
  common::require_memory(e);
}

}  // namespace vc3d::geometry
