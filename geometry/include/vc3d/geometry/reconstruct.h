#pragma once
// One-call surface reconstruction: MLS (offset constraints, narrow-band MLS, marching cubes or
// CGAL's mesher) or a reference method, with normals estimated when the input has none, and the
// time of every stage.

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "vc3d/geometry/cgal_mesher.h"
#include "vc3d/geometry/marching_cubes.h"
#include "vc3d/geometry/mls_implicit.h"
#include "vc3d/geometry/normals.h"
#include "vc3d/geometry/point_bins.h"
#include "vc3d/geometry/reference_reconstruction.h"

namespace vc3d::geometry {

enum class SurfaceMethod { mls, cgal_poisson, pcl_poisson, pcl_greedy, pcl_mls_greedy };
enum class Mesher { marching_cubes, cgal };

/// "mls", "cgal-poisson", "pcl-poisson", "pcl-greedy", "pcl-mls-greedy".
std::string to_string(SurfaceMethod method);
SurfaceMethod parse_surface_method(const std::string& name);  ///< throws std::invalid_argument
/// "marching-cubes", "cgal".
std::string to_string(Mesher mesher);
Mesher parse_mesher(const std::string& name);  ///< throws std::invalid_argument

/// Options of reconstruct.
struct ReconstructOptions {
  SurfaceMethod method = SurfaceMethod::mls;  // MLS or a reference method
  Mesher mesher = Mesher::marching_cubes;     // zero-set mesher for MLS
  int resolution = 128;                       // voxels along the grid's longest side (MLS)
  double margin_fraction = 0.05;              // grid margin around the points' bbox (MLS)
  OffsetConstraintOptions constraints;        // MLS constraints
  MlsOptions mls;                             // MLS fit
  MarchingCubesOptions marching_cubes;        // mesher options
  CgalMesherOptions cgal_mesher;
  double trim_factor = 3.0;                   // MLS: drop triangles whose centroid is farther than
                                              // trim_factor x max(mean point spacing, voxel) from
                                              // every input point (0: keep all; holes in the
                                              // data then close where the band spans them)
  int brick_cells = 128;                      // MLS: the grid is evaluated and meshed in bricks of
                                              // this many cells per axis (memory: one brick)
  double bin_voxels = 1.0;                    // MLS: when points are denser than the grid (on
                                              // average >= bin_min_points per cell of this side
                                              // in voxels), each cell's points become one
                                              // representative (mean position and normal); 0: off
  double bin_min_points = 1.25;               // ... the mean occupancy that switches binning on
                                              // (measured: the course bunny at res 128 has 1.16,
                                              // 10^6 noisy scan samples at res 512 1.37)
  int outlier_neighbours = 4;                 // MLS: points with fewer other points than this within
                                              // the support radius are dropped as outliers (an
                                              // isolated point cannot support a fit); 0: keep all
  bool adapt_to_noise = true;                 // MLS: estimate the points' noise sigma (estimate_noise,
                                              // on every s-th point, at most 65,536); above half a
                                              // voxel, average it before binning (every point onto
                                              // its neighbours' plane within 6 sigma,
                                              // project_to_local_planes; points beyond 4 sigma of it
                                              // dropped as outliers), and count outliers in input
                                              // points (see mls_mesh_bricks). Below, nothing changes.
  bool flip_inward_normals = true;            // flip every normal when they point inwards overall
                                              // (sum of (p - c) . n < 0, c the bbox centre)
  double halo_voxels = 24;                    // MLS over several processes: each keeps the points
                                              // within this many voxels of its slab (must cover
                                              // twice the support plus the band: checked)
  ReferenceOptions reference;                 // reference methods
  NormalEstimationOptions normals;            // used only when the input has no normals
};

/// Wall time of one stage.
struct StageTime {
  std::string name;
  double seconds = 0;
};

/// Result of reconstruct.
struct Reconstruction {
  TriangleMesh mesh;
  OffsetConstraints constraints;  ///< MLS only (empty otherwise)
  Grid3 grid;                     ///< MLS only
  MlsGridStats mls_stats;         ///< MLS only
  bool normals_estimated = false; ///< the input had no normals
  bool normals_flipped = false;   ///< the input's normals pointed inwards and were flipped
  std::int64_t input_points = 0;  ///< points read
  std::int64_t mls_points = 0;    ///< points MLS used (representatives when binned)
  bool binned = false;            ///< MLS used per-cell representatives
  std::int64_t bricks = 0;        ///< MLS bricks that held part of the narrow band
  std::int64_t outliers = 0;      ///< MLS points dropped as outliers
  double noise = 0;               ///< MLS: the noise estimated (input units; 0 when not estimated)
  bool noise_adapted = false;     ///< MLS: the noise was averaged before binning (adapt_to_noise)
  std::vector<StageTime> stages;  ///< in order
  double total_seconds = 0;       ///< sum of the stages
};

/// Progress of a long stage: `done` of `total` units (points, bricks) finished.
using ReconstructProgress = std::function<void(const std::string& stage, std::int64_t done, std::int64_t total)>;

/// One finished brick of an MLS reconstruction (marching cubes): what a stopped run keeps, and
/// what a resumed run passes back instead of evaluating the brick again.
struct FinishedBrick {
  std::int64_t brick = 0;  ///< brick index (BrickLayout, x fastest)
  GridMesh part;           ///< its trimmed keyed mesh; no faces: the brick holds no surface
  bool active = false;     ///< it held part of the narrow band (counted in Reconstruction::bricks)
  MlsGridStats stats;      ///< what evaluating it added (blocks, evaluated and outside vertices; radius 0)
};

/// Stopping the brick loop of an MLS reconstruction at a brick boundary, and resuming it.
/// The parts of a brick depend only on the input and the options, and the bricks are welded in
/// brick order, so a run resumed with the same input and options gives the uninterrupted mesh
/// bit for bit. (CGAL's mesher and the reference methods have no bricks: they ignore it.)
struct BrickResume {
  /// In: bricks finished by an earlier run with the same input and options, in any order; they
  /// are not evaluated again. Out, when `stopped`: every finished brick (those passed in and
  /// this run's), in brick order.
  std::vector<FinishedBrick> finished;
  /// Polled before every brick that is evaluated; true stops the loop there (null: never).
  std::function<bool()> stop;
  /// Out: the loop stopped before its last brick; the returned Reconstruction then has no mesh.
  bool stopped = false;
};

/// Reconstructs a surface from `cloud` (normals are estimated and oriented when it has none).
/// MLS runs in bricks of options.brick_cells: its memory is the constraints, one brick and the
/// mesh, never the dense grid.
/// Throws std::invalid_argument for bad input or options, std::runtime_error when a stage fails,
/// vc3d::InputError when its estimated memory (estimate_reconstruct_memory with the points MLS
/// keeps, reconstruct_memory.h) exceeds the available memory, before normals and MLS.
Reconstruction reconstruct(const PointCloud& cloud, const ReconstructOptions& options = {},
                           const ReconstructProgress& progress = {});

/// Throws std::invalid_argument naming the first option of `options` out of range (what
/// reconstruct checks before any work; tools call it before they write anything).
void validate(const ReconstructOptions& options);

/// The same reconstruction from a point file of any format of point_io.h (PLY, PCD, XYZ, PWN,
/// OFF, OBJ). Binary PLY is read in chunks, in two passes (bounding box, then binning), so a scan
/// larger than memory works when its representatives fit; other formats are read whole. Equal
/// to reconstruct(read_points(path), options) for MLS; the reference methods read the file whole.
/// Refuses an estimate beyond the available memory as reconstruct does, once the points MLS
/// keeps are known (after the binning pass).
/// `resume` (optional): stop at a brick boundary when resume->stop() says so, and skip the bricks
/// it holds as finished (see BrickResume); throws std::invalid_argument for a finished brick
/// outside the grid's layout or given twice.
Reconstruction reconstruct_file(const std::filesystem::path& path, const ReconstructOptions& options = {},
                                const ReconstructProgress& progress = {}, BrickResume* resume = nullptr);

/// One process's share of an MLS reconstruction split over `count` processes.
/// With oriented input (the file has normals), process `index` reads only points
/// [n index / count, n (index + 1) / count) of the file. The bounding box (min over processes)
/// and the points per brick layer (summed) give every process the same grid and the same cut
/// into slabs of whole brick layers along the grid's longest axis, balanced by point count; each
/// point is then sent (`exchange`) to the processes whose slab plus a halo of
/// options.halo_voxels (rounded out to whole binning cells) holds it, and each process meshes
/// the bricks of its slab. Global quantities (occupied cells, representatives, mean spacing, the
/// inward-normal vote, outliers) are summed over the processes with `sum_over_processes`, in
/// fixed point, and the per-cell representatives are fixed-point means (point_bins.h), so every
/// process decides as one process would and the welded mesh equals reconstruct_file's. Without
/// normals (they are estimated, which needs the whole cloud) every process reads the whole input
/// and takes bricks b % count == index.
/// reconstruct_file_share fills `parts` (unwelded, one per brick with triangles) and
/// `part_bricks`; welding every share's parts in brick order gives reconstruct_file's mesh.
struct BrickShare {
  int index = 0;
  int count = 1;
  /// Replaces each entry by its sum over the processes (an MPI_Allreduce with MPI_SUM); needed
  /// when count > 1. Every process calls it the same number of times, in the same order.
  std::function<void(std::vector<std::int64_t>&)> sum_over_processes;
  /// Replaces each entry by its minimum over the processes (MPI_Allreduce with MPI_MIN); needed
  /// when count > 1 with oriented input. Collective, as sum_over_processes.
  std::function<void(std::vector<double>&)> min_over_processes;
  /// Sends outgoing[q] to process q and returns what every process sent to this one, in process
  /// order (MPI_Alltoallv); needed when count > 1 with oriented input. Collective.
  std::function<std::vector<char>(const std::vector<std::vector<char>>&)> exchange;
  // Filled by reconstruct_file_share:
  std::vector<GridMesh> parts;
  std::vector<std::int64_t> part_bricks;
  bool slab = false;             ///< the grid was cut into slabs (else bricks b % count)
  int axis = -1;                 ///< slab axis (0 x, 1 y, 2 z)
  std::int64_t first_layer = 0;  ///< this process's brick layers along `axis`: [first, end)
  std::int64_t end_layer = 0;
  std::int64_t points_read = 0;  ///< input points this process read from the file
  std::int64_t points_kept = 0;  ///< input points this process kept (its slab and halo)
};

/// reconstruct_file for one share of the work (share may be null: the whole grid, welded).
/// The returned Reconstruction has no mesh when `share` is given; its counts (input points,
/// MLS points, outliers) are the whole input's.
/// `resume` as for reconstruct_file (one process: share null or of count 1).
Reconstruction reconstruct_file_share(const std::filesystem::path& path, const ReconstructOptions& options,
                                      BrickShare* share, const ReconstructProgress& progress = {},
                                      BrickResume* resume = nullptr);

/// Cuts layers holding `points_per_layer` points into `count` runs of consecutive layers with
/// about equal point counts: count + 1 boundaries, from 0 to the number of layers, non-decreasing
/// (a run may be empty when count exceeds the occupied layers). Throws std::invalid_argument for
/// count < 1 or a negative count.
std::vector<std::int64_t> split_layers(const std::vector<std::int64_t>& points_per_layer, int count);

// Building blocks of reconstruct, for drivers that split the work.

/// The bricks of a grid: brick (a, b, c) holds cells [a C, min((a + 1) C, cells)) per axis.
struct BrickLayout {
  Eigen::Vector3i bricks = Eigen::Vector3i::Zero();  ///< bricks per axis
  int cells = 128;                                   ///< C
  std::int64_t count() const { return std::int64_t(bricks.x()) * bricks.y() * bricks.z(); }
  /// Brick index (x fastest) -> its first cell and its cell count per axis.
  std::pair<Eigen::Vector3i, Eigen::Vector3i> box(const Grid3& grid, std::int64_t brick) const;
};
BrickLayout brick_layout(const Grid3& grid, int brick_cells);

/// Whether binning pays: mean points per occupied cell >= options.bin_min_points.
bool binning_pays(std::int64_t points, std::int64_t cells, const ReconstructOptions& options);

/// The support radius of MLS when options.mls.radius is 0: max(radius_spacing_factor x spacing,
/// 2 voxels), spacing = mean nearest-neighbour spacing of the points MLS uses divided by the
/// square root of their mean count (the input's own spacing when they are representatives).
double auto_support_radius(double mean_spacing, double mean_count, const ReconstructOptions& options,
                           double voxel_size);

/// The offset constraints' first eps when options.constraints.initial_epsilon is 0:
/// min(0.01 x diagonal, radius / 2), so the offsets lie inside the MLS support.
double initial_offset(double diagonal, double radius);

/// MLS meshes of the given bricks of `grid` from oriented points (outlier removal, constraints,
/// MLS, marching cubes, trimming), one keyed part per brick with triangles; the parts weld into one mesh.
/// `radius` is the support (resolved). Adds to `stats`.
struct BrickMeshes {
  std::vector<GridMesh> parts;
  OffsetConstraints constraints;
  MlsGridStats stats;
  std::vector<std::int64_t> part_bricks;  ///< brick index of each part
  std::int64_t bricks = 0;    ///< bricks that held part of the narrow band
  std::int64_t outliers = 0;  ///< points dropped by options.outlier_neighbours
};
/// `owned` (optional, one flag per point): count only these points' outliers (a process's own
/// points, not its halo's). `resume` (optional): bricks of `bricks` already finished are taken
/// from it instead of evaluated, and resume->stop() may stop the loop (BrickResume); when it
/// does, the returned parts are empty and resume->finished holds every finished brick.
/// `counts` (optional, one per point: the input points each representative stands for): a point
/// is then an outlier when the others within the support stand for fewer than
/// outlier_neighbours x `mean_count` input points (a stray point of a noisy scan sits alone in
/// its cell, among cells of several points); without it, when fewer than outlier_neighbours
/// other points lie there.
BrickMeshes mls_mesh_bricks(const PointCloud& oriented, const Grid3& grid, const ReconstructOptions& options,
                            double radius, double trim_distance, const std::vector<std::int64_t>& bricks,
                            const ReconstructProgress& progress = {}, const std::vector<char>* owned = nullptr,
                            BrickResume* resume = nullptr, const std::vector<std::int32_t>* counts = nullptr,
                            double mean_count = 1.0);

}  // namespace vc3d::geometry
