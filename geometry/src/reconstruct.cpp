#include "vc3d/geometry/reconstruct.h"

#include <chrono>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <vector>

#include "kd_tree.h"
#include "vc3d/geometry/point_io.h"

namespace vc3d::geometry {
namespace {

class Stopwatch {
 public:
  explicit Stopwatch(Reconstruction& r) : r_(r), start_(std::chrono::steady_clock::now()) {}
  void lap(const std::string& name) {
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - start_).count();
    r_.stages.push_back({name, s});
    r_.total_seconds += s;
    start_ = now;
  }

 private:
  Reconstruction& r_;
  std::chrono::steady_clock::time_point start_;
};

// Drops the faces of `part` whose centroid lies farther than `max_distance` from every point of
// `tree` (weld drops the vertices no face uses).
void trim_far_faces(GridMesh& part, const detail::KdTree& tree, double max_distance) {
  const TriangleMesh& mesh = part.mesh;
  std::vector<char> keep(std::size_t(mesh.faces.rows()), 0);
#pragma omp parallel for schedule(static)
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const Eigen::RowVector3d c = (mesh.vertices.row(mesh.faces(f, 0)) + mesh.vertices.row(mesh.faces(f, 1)) +
                                  mesh.vertices.row(mesh.faces(f, 2))) / 3.0;
    keep[std::size_t(f)] = tree.nearest(c.data()).second <= max_distance * max_distance;
  }
  Faces kept(std::count(keep.begin(), keep.end(), 1), 3);
  Eigen::Index next = 0;
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f)
    if (keep[std::size_t(f)]) kept.row(next++) = mesh.faces.row(f);
  part.mesh.faces = std::move(kept);
}

// Oriented points for MLS: the input or its per-cell representatives, with normals estimated
// when missing and flipped when they point inwards.
struct Prepared {
  PointCloud cloud;
  double mean_count = 1.0;  // input points per point of `cloud`
  bool binned = false, estimated = false, flipped = false;
  std::int64_t input_points = 0;
};

PointBins make_bins(const Grid3& grid, const ReconstructOptions& options) {
  return PointBins(grid.origin, options.bin_voxels * grid.voxel_size);
}

// Estimates normals when missing, flips inward ones, and records both.
void orient(Prepared& p, const ReconstructOptions& options, Stopwatch& clock) {
  if (!p.cloud.has_normals()) {
    p.cloud.normals = estimate_normals(p.cloud.points, options.normals);
    p.estimated = true;
    clock.lap("normals");
  }
  if (options.flip_inward_normals && p.cloud.points.rows() > 0) {
    const Eigen::RowVector3d centre =
        0.5 * (p.cloud.points.colwise().minCoeff() + p.cloud.points.colwise().maxCoeff());
    double outward = 0;
    for (Eigen::Index i = 0; i < p.cloud.points.rows(); ++i)
      outward += (p.cloud.points.row(i) - centre).dot(p.cloud.normals.row(i));
    if (outward < 0) {
      p.cloud.normals = -p.cloud.normals;
      p.flipped = true;
    }
  }
}

// `share` (optional): mesh only that share of the bricks and leave the parts unwelded in it.
void mls_from_prepared(const Prepared& p, const Grid3& grid, const ReconstructOptions& options,
                       const ReconstructProgress& progress, Stopwatch& clock, Reconstruction& r,
                       BrickShare* share = nullptr) {
  r.grid = grid;
  r.input_points = p.input_points;
  r.mls_points = p.cloud.points.rows();
  r.binned = p.binned;
  r.normals_estimated = p.estimated;
  r.normals_flipped = p.flipped;
  const double spacing = mean_point_spacing(p.cloud.points);
  const double radius = options.mls.radius > 0 ? options.mls.radius
                                               : auto_support_radius(spacing, p.mean_count, options, grid.voxel_size);
  const double trim = options.trim_factor * std::max(spacing / std::sqrt(p.mean_count), grid.voxel_size);
  if (options.mesher == Mesher::cgal) {
    OffsetConstraintOptions co = options.constraints;
    if (co.initial_epsilon == 0) co.initial_epsilon = initial_offset(bounding_box_diagonal(p.cloud.points), radius);
    r.constraints = make_offset_constraints(p.cloud, co);
    clock.lap("constraints");
    MlsOptions o = options.mls;
    o.radius = radius;
    const SparseGrid field = mls_implicit_grid(r.constraints, grid, o, &r.mls_stats);
    clock.lap("mls");
    r.mesh = cgal_mesh_implicit(field, options.cgal_mesher);
    clock.lap("cgal-mesher");
    r.bricks = 1;
    return;
  }
  // The first offset must lie inside the support, or a vertex near the surface sees only zero
  // constraints (a dense scan's support is a few voxels, far below 1% of the diagonal).
  ReconstructOptions resolved = options;
  if (resolved.constraints.initial_epsilon == 0)
    resolved.constraints.initial_epsilon = initial_offset(bounding_box_diagonal(p.cloud.points), radius);
  const BrickLayout layout = brick_layout(grid, options.brick_cells);
  std::vector<std::int64_t> all;
  for (std::int64_t b = 0; b < layout.count(); ++b)
    if (!share || b % share->count == share->index) all.push_back(b);
  BrickMeshes meshes = mls_mesh_bricks(p.cloud, grid, resolved, radius, trim, all, progress);
  r.constraints = std::move(meshes.constraints);
  r.mls_stats = meshes.stats;
  r.bricks = meshes.bricks;
  r.outliers = meshes.outliers;
  clock.lap("mls-bricks");
  if (share) {
    share->parts = std::move(meshes.parts);
    share->part_bricks = std::move(meshes.part_bricks);
    return;
  }
  r.mesh = weld(meshes.parts);
  clock.lap("weld");
}

}  // namespace

void validate(const ReconstructOptions& options) {
  auto fail = [](const std::string& what, double value, const std::string& expected) {
    throw std::invalid_argument("reconstruct: options." + what + " = " + std::to_string(value) + "; expected " + expected);
  };
  if (!(options.trim_factor >= 0) || !std::isfinite(options.trim_factor)) fail("trim_factor", options.trim_factor, ">= 0");
  if (!(options.mls.radius >= 0) || !std::isfinite(options.mls.radius)) fail("mls.radius", options.mls.radius, ">= 0");
  if (options.outlier_neighbours < 0 || options.outlier_neighbours > 1000)
    fail("outlier_neighbours", options.outlier_neighbours, "[0, 1000]");
  if (options.brick_cells < 8 || options.brick_cells > 4096) fail("brick_cells", options.brick_cells, "[8, 4096]");
  if (!(options.bin_voxels >= 0) || options.bin_voxels > 16) fail("bin_voxels", options.bin_voxels, "[0, 16]");
  if (!(options.bin_min_points >= 1) || !std::isfinite(options.bin_min_points))
    fail("bin_min_points", options.bin_min_points, ">= 1");
}

std::string to_string(SurfaceMethod method) {
  switch (method) {
    case SurfaceMethod::mls: return "mls";
    case SurfaceMethod::cgal_poisson: return "cgal-poisson";
    case SurfaceMethod::pcl_poisson: return "pcl-poisson";
    case SurfaceMethod::pcl_greedy: return "pcl-greedy";
    case SurfaceMethod::pcl_mls_greedy: return "pcl-mls-greedy";
  }
  return "unknown";
}

SurfaceMethod parse_surface_method(const std::string& name) {
  for (SurfaceMethod m : {SurfaceMethod::mls, SurfaceMethod::cgal_poisson, SurfaceMethod::pcl_poisson,
                          SurfaceMethod::pcl_greedy, SurfaceMethod::pcl_mls_greedy})
    if (to_string(m) == name) return m;
  throw std::invalid_argument("method '" + name +
                              "' is unknown; expected mls, cgal-poisson, pcl-poisson, pcl-greedy or pcl-mls-greedy");
}

std::string to_string(Mesher mesher) { return mesher == Mesher::cgal ? "cgal" : "marching-cubes"; }

Mesher parse_mesher(const std::string& name) {
  if (name == "marching-cubes") return Mesher::marching_cubes;
  if (name == "cgal") return Mesher::cgal;
  throw std::invalid_argument("mesher '" + name + "' is unknown; expected marching-cubes or cgal");
}

std::pair<Eigen::Vector3i, Eigen::Vector3i> BrickLayout::box(const Grid3& grid, std::int64_t brick) const {
  const Eigen::Vector3i index(int(brick % bricks.x()), int((brick / bricks.x()) % bricks.y()),
                              int(brick / (std::int64_t(bricks.x()) * bricks.y())));
  const Eigen::Vector3i first = index * cells;
  const Eigen::Vector3i count = (first + Eigen::Vector3i::Constant(cells)).cwiseMin(grid.cells) - first;
  return {first, count};
}

BrickLayout brick_layout(const Grid3& grid, int brick_cells) {
  if (brick_cells < 1) throw std::invalid_argument("brick_layout: brick_cells = " + std::to_string(brick_cells) + "; expected >= 1");
  BrickLayout layout;
  layout.cells = brick_cells;
  for (int a = 0; a < 3; ++a) layout.bricks[a] = (grid.cells[a] + brick_cells - 1) / brick_cells;
  return layout;
}

bool binning_pays(std::int64_t points, std::int64_t cells, const ReconstructOptions& options) {
  return options.bin_voxels > 0 && cells > 0 && double(points) >= options.bin_min_points * double(cells);
}

double initial_offset(double diagonal, double radius) {
  const double eps = 0.01 * diagonal;
  return radius > 0 ? std::min(eps, 0.5 * radius) : eps;
}

double auto_support_radius(double mean_spacing, double mean_count, const ReconstructOptions& options,
                           double voxel_size) {
  const double spacing = mean_spacing / std::sqrt(std::max(1.0, mean_count));
  return std::max(options.mls.radius_spacing_factor * spacing, 2.0 * voxel_size);
}

BrickMeshes mls_mesh_bricks(const PointCloud& oriented, const Grid3& grid, const ReconstructOptions& options,
                            double radius, double trim_distance, const std::vector<std::int64_t>& bricks,
                            const ReconstructProgress& progress) {
  BrickMeshes out;
  // Outliers: points with fewer than outlier_neighbours others within the support.
  PointCloud kept_points;
  const PointCloud* used = &oriented;
  std::unique_ptr<detail::KdTree> all;  // over `oriented`, kept for trimming when nothing is dropped
  if (options.outlier_neighbours > 0) {
    all = std::make_unique<detail::KdTree>(oriented.points);
    std::vector<char> keep(std::size_t(oriented.points.rows()), 1);
#pragma omp parallel
    {
      std::vector<std::pair<std::size_t, double>> matches;
#pragma omp for schedule(dynamic, 1024)
      for (Eigen::Index i = 0; i < oriented.points.rows(); ++i) {
        all->radius(oriented.points.row(i).data(), radius, matches);
        keep[std::size_t(i)] = std::int64_t(matches.size()) - 1 >= options.outlier_neighbours;
      }
    }
    out.outliers = std::count(keep.begin(), keep.end(), 0);
    if (out.outliers > 0) {
      const Eigen::Index m = oriented.points.rows() - out.outliers;
      kept_points.points.resize(m, 3);
      kept_points.normals.resize(m, 3);
      Eigen::Index next = 0;
      for (Eigen::Index i = 0; i < oriented.points.rows(); ++i) {
        if (!keep[std::size_t(i)]) continue;
        kept_points.points.row(next) = oriented.points.row(i);
        kept_points.normals.row(next++) = oriented.normals.row(i);
      }
      used = &kept_points;
    }
  }
  if (used->points.rows() < 1)
    throw std::invalid_argument("reconstruct: every point was dropped as an outlier (options.outlier_neighbours = " +
                                std::to_string(options.outlier_neighbours) + ")");
  out.constraints = make_offset_constraints(*used, options.constraints);
  if (progress) progress("constraints", used->points.rows(), used->points.rows());
  MlsOptions o = options.mls;
  o.radius = radius;
  const MlsImplicit mls(out.constraints, o, grid.voxel_size);
  const BrickLayout layout = brick_layout(grid, options.brick_cells);
  // Bricks the narrow band reaches: those within band_voxels (plus a block) of a point.
  std::vector<std::uint8_t> reached(std::size_t(layout.count()), o.narrow_band ? 0 : 1);
  if (o.narrow_band) {
    const double reach = (o.band_voxels + o.block_size) * grid.voxel_size;
    for (Eigen::Index i = 0; i < used->points.rows(); ++i) {
      int lo[3], hi[3];
      for (int a = 0; a < 3; ++a) {
        const double u0 = (used->points(i, a) - reach - grid.origin[a]) / grid.voxel_size;
        const double u1 = (used->points(i, a) + reach - grid.origin[a]) / grid.voxel_size;
        lo[a] = std::clamp(int(std::floor(u0)), 0, grid.cells[a] - 1) / layout.cells;
        hi[a] = std::clamp(int(std::ceil(u1)), 0, grid.cells[a] - 1) / layout.cells;
      }
      for (int z = lo[2]; z <= hi[2]; ++z)
        for (int y = lo[1]; y <= hi[1]; ++y)
          for (int x = lo[0]; x <= hi[0]; ++x)
            reached[std::size_t((std::int64_t(z) * layout.bricks.y() + y) * layout.bricks.x() + x)] = 1;
    }
  }
  std::unique_ptr<detail::KdTree> tree;
  if (trim_distance > 0) tree = all && used == &oriented ? std::move(all) : std::make_unique<detail::KdTree>(used->points);
  std::int64_t done = 0;
  for (const std::int64_t b : bricks) {
    if (b < 0 || b >= layout.count())
      throw std::invalid_argument("mls_mesh_bricks: brick " + std::to_string(b) + " is outside [0, " +
                                  std::to_string(layout.count()) + ")");
    ++done;
    if (!reached[std::size_t(b)]) continue;
    const auto [first, cells] = layout.box(grid, b);
    const SparseGrid field = mls.evaluate_box(grid, first, cells + Eigen::Vector3i::Ones(), &out.stats,
                                              /*tile_values=*/options.marching_cubes.mesh_tiles);
    if (field.active_blocks() > 0) ++out.bricks;
    GridMesh part = marching_cubes_keyed(field, options.marching_cubes);
    if (tree) trim_far_faces(part, *tree, trim_distance);
    if (part.mesh.faces.rows() > 0) {
      out.parts.push_back(std::move(part));
      out.part_bricks.push_back(b);
    }
    if (progress) progress("mls", done, std::int64_t(bricks.size()));
  }
  out.stats.radius = mls.radius();
  return out;
}

Reconstruction reconstruct(const PointCloud& input, const ReconstructOptions& options,
                           const ReconstructProgress& progress) {
  if (input.points.rows() < 3)
    throw std::invalid_argument("reconstruct: the cloud has " + std::to_string(input.points.rows()) +
                                " points; expected >= 3");
  validate(input, "reconstruct: cloud");
  validate(options);
  Reconstruction r;
  Stopwatch clock(r);
  if (options.method != SurfaceMethod::mls) {
    Prepared p;
    p.cloud = input;
    p.input_points = input.points.rows();
    orient(p, options, clock);
    r.normals_estimated = p.estimated;
    r.normals_flipped = p.flipped;
    r.input_points = p.input_points;
    // The reference methods carry the same names as their SurfaceMethod.
    r.mesh = reconstruct_reference(p.cloud, parse_reference_method(to_string(options.method)), options.reference);
    clock.lap(to_string(options.method));
    return r;
  }
  const Grid3 grid = make_grid(input.points, options.resolution, options.margin_fraction);
  Prepared p;
  p.input_points = input.points.rows();
  if (options.bin_voxels > 0) {
    PointBins bins = make_bins(grid, options);
    bins.add(input);
    if (binning_pays(p.input_points, bins.cells(), options)) {
      BinnedCloud b = bins.representatives();
      p.cloud = std::move(b.cloud);
      p.mean_count = double(p.input_points) / double(std::max<Eigen::Index>(1, p.cloud.points.rows()));
      p.binned = true;
    }
    clock.lap("bin");
  }
  if (!p.binned) p.cloud = input;
  orient(p, options, clock);
  mls_from_prepared(p, grid, options, progress, clock, r);
  return r;
}

Reconstruction reconstruct_file(const std::filesystem::path& path, const ReconstructOptions& options,
                                const ReconstructProgress& progress) {
  return reconstruct_file_share(path, options, nullptr, progress);
}

Reconstruction reconstruct_file_share(const std::filesystem::path& path, const ReconstructOptions& options,
                                      BrickShare* share, const ReconstructProgress& progress) {
  if (share && (share->count < 1 || share->index < 0 || share->index >= share->count))
    throw std::invalid_argument("reconstruct_file_share: share " + std::to_string(share->index) + " of " +
                                std::to_string(share->count) + "; expected 0 <= index < count");
  validate(options);
  if (options.method != SurfaceMethod::mls) {
    if (share && share->count > 1)
      throw std::invalid_argument("reconstruct: only MLS splits over processes; method " + to_string(options.method) +
                                  " runs in one");
    return reconstruct(read_points(path), options, progress);
  }
  Reconstruction r;
  Stopwatch clock(r);
  PointStream stream(path);
  const std::int64_t n = stream.size();
  if (n < 3) throw std::invalid_argument("reconstruct: " + path.string() + " has " + std::to_string(n) + " points; expected >= 3");
  constexpr std::int64_t kChunk = 1 << 20;
  // Pass 1: the bounding box.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (std::int64_t done = 0; done < n;) {
    const PointCloud chunk = stream.read(kChunk);
    lo = lo.cwiseMin(chunk.points.colwise().minCoeff().transpose());
    hi = hi.cwiseMax(chunk.points.colwise().maxCoeff().transpose());
    done += chunk.points.rows();
    if (progress) progress("read-bounds", done, n);
  }
  clock.lap("read-bounds");
  const Grid3 grid = make_grid(lo, hi, options.resolution, options.margin_fraction);
  Prepared p;
  p.input_points = n;
  if (options.bin_voxels > 0) {
    // Pass 2: binning.
    PointBins bins = make_bins(grid, options);
    stream.seek(0);
    for (std::int64_t done = 0; done < n;) {
      const PointCloud chunk = stream.read(kChunk);
      bins.add(chunk);
      done += chunk.points.rows();
      if (progress) progress("read-bin", done, n);
    }
    if (binning_pays(n, bins.cells(), options)) {
      BinnedCloud b = bins.representatives();
      p.cloud = std::move(b.cloud);
      p.mean_count = double(n) / double(std::max<Eigen::Index>(1, p.cloud.points.rows()));
      p.binned = true;
    }
    clock.lap("read-bin");
  }
  if (!p.binned) {
    // Sparser than the grid: MLS uses every point, read whole.
    stream.seek(0);
    p.cloud = stream.read(n);
    clock.lap("read");
  }
  if (p.cloud.points.rows() < 3)
    throw std::invalid_argument("reconstruct: " + path.string() + " has fewer than 3 usable points");
  orient(p, options, clock);
  mls_from_prepared(p, grid, options, progress, clock, r, share);
  return r;
}

}  // namespace vc3d::geometry
