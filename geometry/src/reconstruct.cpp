#include "vc3d/geometry/reconstruct.h"

#include <chrono>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <unordered_map>
#include <stdexcept>
#include <vector>

#include "kd_tree.h"
#include "vc3d/geometry/noise.h"
#include "vc3d/geometry/point_io.h"
#include "vc3d/geometry/reconstruct_memory.h"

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
  double mean_count = 1.0;  // input points per point of `cloud` (the whole input's)
  bool binned = false, estimated = false, flipped = false;
  std::int64_t input_points = 0;   // the whole input's
  std::int64_t mls_points = 0;     // points of `cloud` over every process
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // the input's bounding-box centre and diagonal
  double diagonal = 0;
  std::vector<char> owned;          // points of `cloud` this process owns (empty: all)
  const BrickShare* share = nullptr;  // sums over processes (null: one process)
  std::vector<std::int32_t> counts;  // input points per point of `cloud` (binned)
  double noise = 0;                 // estimated noise (input units)
  bool noise_adapted = false;       // the noise was averaged (project_to_local_planes)
  std::int64_t noise_outliers = 0;  // points the averaging dropped as outliers
};

// Noise: estimated on every s-th input point (by index in the input, so that every path and
// every split of the work samples the same points), at most kNoiseSample of them. Noise above
// kNoiseVoxels is averaged before anything else: every input point moves onto the plane of its
// neighbours within kProjectSigmas noise deviations (project_to_local_planes, which leaves about
// 15% of it), and the rest runs on that.
constexpr std::int64_t kNoiseSample = 65536;
constexpr double kNoiseVoxels = 0.5;
constexpr double kProjectSigmas = 6.0;
constexpr int kProjectStride = 4;  // planes fitted at every 4th point

std::int64_t noise_stride(std::int64_t n) { return std::max<std::int64_t>(1, (n + kNoiseSample - 1) / kNoiseSample); }

// Estimates the noise of `sample` (the every-s-th input points) and whether to average it.
void plan_noise(const Points& sample, const Grid3& grid, const ReconstructOptions& options, Prepared& p) {
  if (!options.adapt_to_noise || sample.rows() == 0) return;
  NoiseOptions no;
  no.max_points = kNoiseSample;
  p.noise = estimate_noise(sample, no);
  p.noise_adapted = p.noise > kNoiseVoxels * grid.voxel_size;
}

// The input with its noise averaged (plan_noise said so). Points farther than kFarSigmas noise
// deviations from their plane, or with no plane (fewer than three neighbours within the
// window), are outliers: Gaussian noise puts 6e-5 of the points beyond 4 sigma, while a stray
// point within the support of the surface but outside its window would bump the fit.
constexpr double kFarSigmas = 4.0;

PointCloud averaged(const PointCloud& input, Prepared& p) {
  std::vector<double> offsets;
  PointCloud moved = project_to_local_planes(input, kProjectSigmas * p.noise, {}, kProjectStride, &offsets);
  const double far = kFarSigmas * p.noise;
  Eigen::Index kept = 0;
  for (const double d : offsets) kept += d <= far;  // NaN: no plane
  p.noise_outliers = moved.points.rows() - kept;
  if (p.noise_outliers == 0) return moved;
  PointCloud out;
  out.points.resize(kept, 3);
  if (moved.has_normals()) out.normals.resize(kept, 3);
  if (moved.has_colours()) out.colours.resize(kept, 3);
  if (moved.has_quality()) out.quality.resize(kept);
  Eigen::Index next = 0;
  for (Eigen::Index i = 0; i < moved.points.rows(); ++i) {
    if (!(offsets[std::size_t(i)] <= far)) continue;
    out.points.row(next) = moved.points.row(i);
    if (moved.has_normals()) out.normals.row(next) = moved.normals.row(i);
    if (moved.has_colours()) out.colours.row(next) = moved.colours.row(i);
    if (moved.has_quality()) out.quality(next) = moved.quality(i);
    ++next;
  }
  return out;
}

void set_bounds(Prepared& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  p.centre = 0.5 * (lo + hi);
  p.diagonal = (hi - lo).norm();
}

// Replaces each entry by its sum over the processes of p.share (as is with one process).
void sum_over(const Prepared& p, std::vector<std::int64_t>& values) {
  if (p.share && p.share->count > 1) p.share->sum_over_processes(values);
}

bool owns(const Prepared& p, Eigen::Index i) { return p.owned.empty() || p.owned[std::size_t(i)]; }

PointBins make_bins(const Grid3& grid, const ReconstructOptions& options) {
  return PointBins(grid.origin, options.bin_voxels * grid.voxel_size);
}

// Refuses what cannot fit, now that the points MLS keeps (or the reference method reads) are
// known, before their normals, constraints, bricks and mesh are allocated.
void require_memory_for(const Prepared& p, const ReconstructOptions& options) {
  require_reconstruct_memory(options, p.input_points, p.cloud.has_normals(), p.cloud.points.rows());
}

// Estimates normals when missing, flips inward ones, and records both.
void orient(Prepared& p, const ReconstructOptions& options, Stopwatch& clock) {
  if (!p.cloud.has_normals()) {
    p.cloud.normals = estimate_normals(p.cloud.points, options.normals);
    p.estimated = true;
    clock.lap("normals");
  }
  if (options.flip_inward_normals) {
    // The vote in fixed point (2^-20 of the diagonal): exact, so any split of the points agrees.
    const Eigen::RowVector3d centre = p.centre.transpose();
    const double unit = std::ldexp(std::max(p.diagonal, 1e-300), -20);
    std::vector<std::int64_t> outward{0};
    for (Eigen::Index i = 0; i < p.cloud.points.rows(); ++i)
      if (owns(p, i)) outward[0] += std::llround((p.cloud.points.row(i) - centre).dot(p.cloud.normals.row(i)) / unit);
    sum_over(p, outward);
    if (outward[0] < 0) {
      p.cloud.normals = -p.cloud.normals;
      p.flipped = true;
    }
  }
}

// `share` (optional): mesh only that share of the bricks and leave the parts unwelded in it.
void mls_from_prepared(const Prepared& p, const Grid3& grid, const ReconstructOptions& options,
                       const ReconstructProgress& progress, Stopwatch& clock, Reconstruction& r,
                       BrickShare* share = nullptr, BrickResume* resume = nullptr) {
  r.grid = grid;
  r.input_points = p.input_points;
  r.mls_points = p.mls_points;
  r.binned = p.binned;
  r.normals_estimated = p.estimated;
  r.normals_flipped = p.flipped;
  r.noise = p.noise;
  r.noise_adapted = p.noise_adapted;
  // Mean nearest-neighbour spacing, summed exactly over the owned points of every process.
  const double unit = std::ldexp(std::max(p.diagonal, 1e-300), -30);
  const auto [spacing_units, spaced] = nearest_spacing_sum(p.cloud.points, unit, p.owned);
  std::vector<std::int64_t> spacing_sum{spacing_units, spaced};
  sum_over(p, spacing_sum);
  const double spacing = spacing_sum[1] > 0 ? double(spacing_sum[0]) * unit / double(spacing_sum[1]) : 0.0;
  const double radius = options.mls.radius > 0 ? options.mls.radius
                                               : auto_support_radius(spacing, p.mean_count, options, grid.voxel_size);
  const double trim = options.trim_factor * std::max(spacing / std::sqrt(p.mean_count), grid.voxel_size);
  if (options.mesher == Mesher::cgal) {
    OffsetConstraintOptions co = options.constraints;
    if (co.initial_epsilon == 0) co.initial_epsilon = initial_offset(p.diagonal, radius);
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
    resolved.constraints.initial_epsilon = initial_offset(p.diagonal, radius);
  const BrickLayout layout = brick_layout(grid, options.brick_cells);
  std::vector<std::int64_t> all;
  if (share && share->slab) {
    // What a slab's bricks read from outside it: constraints within the support of a band vertex
    // (and of their points' outlier and offset tests, another support), the band and a block.
    const double needed = 2 * radius + (options.mls.band_voxels + options.mls.block_size + 2) * grid.voxel_size;
    if (needed > options.halo_voxels * grid.voxel_size)
      throw std::runtime_error("reconstruct: the support radius " + std::to_string(radius) + " needs a halo of " +
                               std::to_string(needed / grid.voxel_size) + " voxels between processes; halo_voxels is " +
                               std::to_string(options.halo_voxels) + " (set halo_voxels to at least that)");
    const int a = share->axis;
    for (std::int64_t b = 0; b < layout.count(); ++b) {
      const std::int64_t index[3] = {b % layout.bricks.x(), (b / layout.bricks.x()) % layout.bricks.y(),
                                     b / (std::int64_t(layout.bricks.x()) * layout.bricks.y())};
      if (index[a] >= share->first_layer && index[a] < share->end_layer) all.push_back(b);
    }
  } else {
    for (std::int64_t b = 0; b < layout.count(); ++b)
      if (!share || b % share->count == share->index) all.push_back(b);
  }
  // A slab without points (more processes than occupied layers) meshes nothing, but still takes
  // part in the sums below.
  BrickMeshes meshes = p.cloud.points.rows() == 0 ? BrickMeshes{}
                                                  : mls_mesh_bricks(p.cloud, grid, resolved, radius, trim, all, progress,
                                                                    p.owned.empty() ? nullptr : &p.owned, resume,
                                                                    p.noise_adapted && p.binned ? &p.counts : nullptr, p.mean_count);
  r.constraints = std::move(meshes.constraints);
  r.mls_stats = meshes.stats;
  r.bricks = meshes.bricks;
  std::vector<std::int64_t> outliers{meshes.outliers};
  if (share && share->slab) sum_over(p, outliers);
  r.outliers = outliers[0] + p.noise_outliers;
  clock.lap("mls-bricks");
  if (resume && resume->stopped) return;  // no mesh: the finished bricks are in resume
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
  if (!(options.halo_voxels >= 0) || options.halo_voxels > 4096) fail("halo_voxels", options.halo_voxels, "[0, 4096]");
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
                            const ReconstructProgress& progress, const std::vector<char>* owned,
                            BrickResume* resume, const std::vector<std::int32_t>* counts, double mean_count) {
  if (owned && Eigen::Index(owned->size()) != oriented.points.rows())
    throw std::invalid_argument("mls_mesh_bricks: owned has " + std::to_string(owned->size()) + " entries; expected " +
                                std::to_string(oriented.points.rows()));
  if (counts && Eigen::Index(counts->size()) != oriented.points.rows())
    throw std::invalid_argument("mls_mesh_bricks: counts has " + std::to_string(counts->size()) + " entries; expected " +
                                std::to_string(oriented.points.rows()));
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
        if (counts) {
          std::int64_t others = 0;  // input points the other representatives stand for
          for (const auto& [j, d2] : matches)
            if (Eigen::Index(j) != i) others += (*counts)[j];
          keep[std::size_t(i)] = double(others) >= options.outlier_neighbours * mean_count;
        } else {
          keep[std::size_t(i)] = std::int64_t(matches.size()) - 1 >= options.outlier_neighbours;
        }
      }
    }
    const std::int64_t dropped = std::count(keep.begin(), keep.end(), 0);
    for (std::size_t i = 0; i < keep.size(); ++i) out.outliers += !keep[i] && (!owned || (*owned)[i]);
    if (dropped > 0) {
      const Eigen::Index m = oriented.points.rows() - dropped;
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
  // Bricks an earlier run finished (resume): index into resume->finished.
  std::unordered_map<std::int64_t, std::size_t> given;
  if (resume) {
    std::unordered_map<std::int64_t, char> wanted;
    for (const std::int64_t b : bricks) wanted[b] = 1;
    for (std::size_t i = 0; i < resume->finished.size(); ++i) {
      const std::int64_t b = resume->finished[i].brick;
      if (!wanted.count(b))
        throw std::invalid_argument("mls_mesh_bricks: finished brick " + std::to_string(b) +
                                    " is not one of the bricks to mesh (a checkpoint of another grid?)");
      if (!given.emplace(b, i).second)
        throw std::invalid_argument("mls_mesh_bricks: finished brick " + std::to_string(b) + " is given twice");
    }
    resume->stopped = false;
  }
  // With `resume`, every finished brick in loop order, and the index of its part in out.parts
  // (-1: none), so a stop can hand them all back.
  std::vector<FinishedBrick> records;
  std::vector<std::int64_t> part_of;
  const auto keep = [&](FinishedBrick record, GridMesh&& part) {
    std::int64_t slot = -1;
    if (part.mesh.faces.rows() > 0) {
      slot = std::int64_t(out.parts.size());
      out.parts.push_back(std::move(part));
      out.part_bricks.push_back(record.brick);
    }
    if (resume) {
      records.push_back(std::move(record));
      part_of.push_back(slot);
    }
  };
  std::int64_t done = 0;
  for (const std::int64_t b : bricks) {
    if (b < 0 || b >= layout.count())
      throw std::invalid_argument("mls_mesh_bricks: brick " + std::to_string(b) + " is outside [0, " +
                                  std::to_string(layout.count()) + ")");
    ++done;
    if (const auto it = given.find(b); it != given.end()) {
      FinishedBrick& f = resume->finished[it->second];
      out.stats.active_blocks += f.stats.active_blocks;
      out.stats.total_blocks += f.stats.total_blocks;
      out.stats.evaluated_vertices += f.stats.evaluated_vertices;
      out.stats.outside_vertices += f.stats.outside_vertices;
      out.bricks += f.active ? 1 : 0;
      GridMesh part = std::move(f.part);
      f.part = GridMesh{};
      keep(std::move(f), std::move(part));
      if (progress) progress("mls", done, std::int64_t(bricks.size()));
      continue;
    }
    if (!reached[std::size_t(b)]) continue;
    if (resume && resume->stop && resume->stop()) {
      // Stopped at a brick boundary: hand every finished brick back, in brick order.
      for (std::size_t i = 0; i < records.size(); ++i)
        if (part_of[i] >= 0) records[i].part = std::move(out.parts[std::size_t(part_of[i])]);
      std::stable_sort(records.begin(), records.end(),
                       [](const FinishedBrick& a, const FinishedBrick& c) { return a.brick < c.brick; });
      resume->finished = std::move(records);
      resume->stopped = true;
      out.parts.clear();
      out.part_bricks.clear();
      out.stats.radius = mls.radius();
      return out;
    }
    const auto [first, cells] = layout.box(grid, b);
    const MlsGridStats before = out.stats;
    const SparseGrid field = mls.evaluate_box(grid, first, cells + Eigen::Vector3i::Ones(), &out.stats,
                                              /*tile_values=*/options.marching_cubes.mesh_tiles);
    FinishedBrick record;
    record.brick = b;
    record.active = field.active_blocks() > 0;
    record.stats.active_blocks = out.stats.active_blocks - before.active_blocks;
    record.stats.total_blocks = out.stats.total_blocks - before.total_blocks;
    record.stats.evaluated_vertices = out.stats.evaluated_vertices - before.evaluated_vertices;
    record.stats.outside_vertices = out.stats.outside_vertices - before.outside_vertices;
    if (record.active) ++out.bricks;
    GridMesh part = marching_cubes_keyed(field, options.marching_cubes);
    if (tree) trim_far_faces(part, *tree, trim_distance);
    keep(std::move(record), std::move(part));
    if (progress) progress("mls", done, std::int64_t(bricks.size()));
  }
  if (resume) resume->finished.clear();  // every brick is in out.parts now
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
  const Eigen::Vector3d lo = input.points.colwise().minCoeff().transpose(), hi = input.points.colwise().maxCoeff().transpose();
  if (options.method != SurfaceMethod::mls) {
    Prepared p;
    p.cloud = input;
    p.input_points = input.points.rows();
    set_bounds(p, lo, hi);
    require_memory_for(p, options);
    orient(p, options, clock);
    r.normals_estimated = p.estimated;
    r.normals_flipped = p.flipped;
    r.input_points = p.input_points;
    // The reference methods carry the same names as their SurfaceMethod.
    r.mesh = reconstruct_reference(p.cloud, parse_reference_method(to_string(options.method)), options.reference);
    clock.lap(to_string(options.method));
    return r;
  }
  const Grid3 grid = make_grid(lo, hi, options.resolution, options.margin_fraction);
  Prepared p;
  p.input_points = input.points.rows();
  set_bounds(p, lo, hi);
  PointCloud projected;
  const PointCloud* points = &input;
  if (options.adapt_to_noise) {
    const std::int64_t stride = noise_stride(p.input_points);
    Points sample((p.input_points + stride - 1) / stride, 3);
    for (Eigen::Index i = 0; i < sample.rows(); ++i) sample.row(i) = input.points.row(i * stride);
    plan_noise(sample, grid, options, p);
    if (p.noise_adapted) {
      projected = averaged(input, p);
      points = &projected;
    }
    clock.lap("noise");
  }
  if (options.bin_voxels > 0) {
    PointBins bins = make_bins(grid, options);
    bins.add(*points);
    if (binning_pays(p.input_points, bins.cells(), options)) {
      BinnedCloud b = bins.representatives();
      p.cloud = std::move(b.cloud);
      p.counts = std::move(b.counts);
      p.mean_count = double(p.input_points) / double(std::max<Eigen::Index>(1, p.cloud.points.rows()));
      p.binned = true;
    }
    clock.lap("bin");
  }
  if (!p.binned) p.cloud = points == &projected ? std::move(projected) : input;
  p.mls_points = p.cloud.points.rows();
  require_memory_for(p, options);
  orient(p, options, clock);
  mls_from_prepared(p, grid, options, progress, clock, r);
  return r;
}

Reconstruction reconstruct_file(const std::filesystem::path& path, const ReconstructOptions& options,
                                const ReconstructProgress& progress, BrickResume* resume) {
  return reconstruct_file_share(path, options, nullptr, progress, resume);
}

std::vector<std::int64_t> split_layers(const std::vector<std::int64_t>& points_per_layer, int count) {
  if (count < 1) throw std::invalid_argument("split_layers: count = " + std::to_string(count) + "; expected >= 1");
  std::int64_t total = 0;
  for (const std::int64_t n : points_per_layer) {
    if (n < 0) throw std::invalid_argument("split_layers: a layer holds " + std::to_string(n) + " points; expected >= 0");
    total += n;
  }
  const std::int64_t layers = std::int64_t(points_per_layer.size());
  std::vector<std::int64_t> cut(std::size_t(count) + 1, layers);
  cut[0] = 0;
  // Run q ends at the first layer where the running count reaches q/count of the total.
  std::int64_t running = 0, layer = 0;
  for (int q = 1; q < count; ++q) {
    const long double target = (long double)total * q / count;
    while (layer < layers && running + points_per_layer[std::size_t(layer)] / 2.0L < target)
      running += points_per_layer[std::size_t(layer++)];
    cut[std::size_t(q)] = std::max(layer, cut[std::size_t(q) - 1]);
  }
  return cut;
}

namespace {

constexpr std::int64_t kChunk = 1 << 20;  // points per read

// Points [first, end) of a file: a process's part of it.
struct PointRange {
  std::int64_t first = 0, end = 0;
};

// Process `index` of `count` reads points [n index / count, n (index + 1) / count).
PointRange range_of(std::int64_t n, int index, int count) {
  const auto at = [&](int q) { return std::int64_t((__int128)n * q / count); };
  return {at(index), at(index + 1)};
}

// One pass over points `range` of `stream`, kChunk at a time, reporting progress as `stage`.
void for_each_chunk(PointStream& stream, PointRange range, const char* stage, const ReconstructProgress& progress,
                    const std::function<void(const PointCloud&)>& use) {
  stream.seek(range.first);
  for (std::int64_t done = 0; done < range.end - range.first;) {
    const PointCloud chunk = stream.read(std::min(kChunk, range.end - range.first - done));
    if (chunk.points.rows() == 0)
      throw std::runtime_error("reconstruct: the point stream ended at point " + std::to_string(range.first + done) +
                               " of " + std::to_string(stream.size()));
    use(chunk);
    done += chunk.points.rows();
    if (progress) progress(stage, done, range.end - range.first);
  }
}

void for_each_chunk(PointStream& stream, const char* stage, const ReconstructProgress& progress,
                    const std::function<void(const PointCloud&)>& use) {
  for_each_chunk(stream, {0, stream.size()}, stage, progress, use);
}

// Bounding box of points `range` of `stream` (pass 1); `sample` (optional) gets the points of
// the range whose index in the file is a multiple of `stride`, in file order.
std::pair<Eigen::Vector3d, Eigen::Vector3d> stream_bounds(PointStream& stream, PointRange range,
                                                          const ReconstructProgress& progress,
                                                          std::int64_t stride = 1, std::vector<double>* sample = nullptr) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  std::int64_t at = range.first;
  for_each_chunk(stream, range, "read-bounds", progress, [&](const PointCloud& chunk) {
    lo = lo.cwiseMin(chunk.points.colwise().minCoeff().transpose());
    hi = hi.cwiseMax(chunk.points.colwise().maxCoeff().transpose());
    if (sample) {
      for (std::int64_t i = (at + stride - 1) / stride * stride; i < at + chunk.points.rows(); i += stride)
        for (int a = 0; a < 3; ++a) sample->push_back(chunk.points(Eigen::Index(i - at), a));
    }
    at += chunk.points.rows();
  });
  return {lo, hi};
}

// One oriented point on its way to the processes that keep it.
struct Routed {
  double x[3], n[3];
  std::int64_t index;  // in the file
};

// The slab path of reconstruct_file_share: this process reads its range of the file and sends
// each point to the processes whose slab plus halo holds it; it keeps what it receives. Every
// global decision (binning, the mean count, the normal vote, the spacing) is summed over the
// processes. Fills p (but for orientation) and share's slab fields.
void prepare_slab(PointStream& stream, PointRange mine, const Grid3& grid, const ReconstructOptions& options,
                  BrickShare& share, const ReconstructProgress& progress, Prepared& p, Stopwatch& clock) {
  const std::int64_t n = stream.size();
  const BrickLayout layout = brick_layout(grid, options.brick_cells);
  int axis = 0;
  for (int a = 1; a < 3; ++a)
    if (layout.bricks[a] > layout.bricks[axis]) axis = a;
  // Cells along the axis of size `step` voxels, by the formula cell_key uses, so that points and
  // their cells agree on every process.
  const auto index_of = [&](double x, double step) {
    return std::int64_t(std::floor((x - grid.origin[axis]) / (step * grid.voxel_size)));
  };
  // Pass 2: points per brick layer, summed over the processes: the same cut everywhere.
  std::vector<std::int64_t> per_layer(std::size_t(layout.bricks[axis]), 0);
  for_each_chunk(stream, mine, "read-layers", progress, [&](const PointCloud& chunk) {
    for (Eigen::Index i = 0; i < chunk.points.rows(); ++i)
      ++per_layer[std::size_t(std::clamp<std::int64_t>(index_of(chunk.points(i, axis), layout.cells), 0,
                                                       layout.bricks[axis] - 1))];
  });
  share.sum_over_processes(per_layer);
  const std::vector<std::int64_t> cut = split_layers(per_layer, share.count);
  share.slab = true;
  share.axis = axis;
  share.first_layer = cut[std::size_t(share.index)];
  share.end_layer = cut[std::size_t(share.index) + 1];
  share.points_read = mine.end - mine.first;
  clock.lap("read-layers");
  // Process q owns voxels [own_first(q), own_end(q)) along the axis (open at the grid's ends) and
  // keeps the cells within the halo, rounded out to whole binning cells so every kept cell is
  // complete.
  constexpr std::int64_t kFar = std::int64_t(1) << 40;
  const auto own_first = [&](int q) { return cut[std::size_t(q)] == 0 ? -kFar : cut[std::size_t(q)] * layout.cells; };
  const auto own_end = [&](int q) {
    return cut[std::size_t(q) + 1] >= layout.bricks[axis] ? kFar : cut[std::size_t(q) + 1] * layout.cells;
  };
  const double halo = std::ceil(options.halo_voxels);
  const bool bin = options.bin_voxels > 0;
  const double cell = bin ? options.bin_voxels : 1.0;  // voxels
  std::vector<std::int64_t> keep_first(std::size_t(share.count)), keep_end(std::size_t(share.count));
  for (int q = 0; q < share.count; ++q) {
    keep_first[std::size_t(q)] = std::int64_t(std::floor((double(own_first(q)) - halo) / cell));
    keep_end[std::size_t(q)] = std::int64_t(std::ceil((double(own_end(q)) + halo) / cell));
  }
  // A cell (or raw point) belongs to the process whose owned voxels hold its lower corner.
  const auto owned_cell = [&](std::int64_t c) {
    const double corner = double(c) * cell;
    return corner >= double(own_first(share.index)) && corner < double(own_end(share.index));
  };
  // One pass over this process's range in rounds of kChunk points (the same number of rounds on
  // every process): each point goes to every process that keeps it; `use` gets what arrives,
  // with the points' indices in the file.
  const std::int64_t rounds = std::max<std::int64_t>(1, ((n + share.count - 1) / share.count + kChunk - 1) / kChunk);
  const auto exchange_kept = [&](const char* stage, const std::function<void(const std::vector<Routed>&)>& use) {
    std::int64_t at = mine.first, rounds_done = 0;
    const auto route = [&](const PointCloud& chunk) {
      std::vector<std::vector<char>> outgoing(std::size_t(share.count));
      for (Eigen::Index i = 0; i < chunk.points.rows(); ++i) {
        const std::int64_t c = index_of(chunk.points(i, axis), cell);
        const Routed r{{chunk.points(i, 0), chunk.points(i, 1), chunk.points(i, 2)},
                       {chunk.normals(i, 0), chunk.normals(i, 1), chunk.normals(i, 2)},
                       at + i};
        const char* bytes = reinterpret_cast<const char*>(&r);
        for (int q = 0; q < share.count; ++q)
          if (c >= keep_first[std::size_t(q)] && c < keep_end[std::size_t(q)])
            outgoing[std::size_t(q)].insert(outgoing[std::size_t(q)].end(), bytes, bytes + sizeof(Routed));
      }
      at += chunk.points.rows();
      ++rounds_done;
      const std::vector<char> incoming = share.exchange(outgoing);
      std::vector<Routed> got(incoming.size() / sizeof(Routed));
      std::memcpy(got.data(), incoming.data(), got.size() * sizeof(Routed));
      if (!got.empty()) use(got);
    };
    for_each_chunk(stream, mine, stage, progress, route);
    while (rounds_done < rounds) route(PointCloud{});  // this process's range ran out first
  };
  // The points and normals of routed records.
  const auto cloud_of = [](const std::vector<Routed>& records) {
    PointCloud cloud;
    cloud.points.resize(Eigen::Index(records.size()), 3);
    cloud.normals.resize(Eigen::Index(records.size()), 3);
    for (std::size_t i = 0; i < records.size(); ++i)
      for (int a = 0; a < 3; ++a) {
        cloud.points(Eigen::Index(i), a) = records[i].x[a];
        cloud.normals(Eigen::Index(i), a) = records[i].n[a];
      }
    return cloud;
  };
  p.input_points = n;
  if (bin) {
    // Fixed-point bins: the representatives do not depend on the order the points arrive in.
    PointBins bins = make_bins(grid, options);
    share.points_kept = 0;
    exchange_kept("read-bin", [&](const std::vector<Routed>& got) {
      share.points_kept += std::int64_t(got.size());
      bins.add(cloud_of(got));
    });
    BinnedCloud b = bins.representatives();
    p.owned.assign(b.keys.size(), 0);
    for (std::size_t i = 0; i < b.keys.size(); ++i) p.owned[i] = owned_cell(cell_index(b.keys[i], axis));
    // Over every process: occupied cells (what binning_pays weighs, cancelled ones included) and
    // representatives.
    std::vector<std::int64_t> totals{0, std::int64_t(std::count(p.owned.begin(), p.owned.end(), 1))};
    for (const std::uint64_t key : b.dropped_keys) totals[0] += owned_cell(cell_index(key, axis));
    totals[0] += totals[1];
    sum_over(p, totals);
    clock.lap("read-bin");
    if (binning_pays(n, totals[0], options)) {
      p.cloud = std::move(b.cloud);
      p.mls_points = totals[1];
      p.mean_count = double(n) / double(std::max<std::int64_t>(1, totals[1]));
      p.binned = true;
      return;
    }
  }
  // Sparser than the grid: the raw points of the slab and halo, in file order.
  std::vector<Routed> kept;
  exchange_kept("read", [&](const std::vector<Routed>& got) { kept.insert(kept.end(), got.begin(), got.end()); });
  std::sort(kept.begin(), kept.end(), [](const Routed& a, const Routed& b) { return a.index < b.index; });
  p.cloud = cloud_of(kept);
  const std::int64_t total = std::int64_t(kept.size());
  share.points_kept = total;
  p.owned.assign(std::size_t(total), 0);
  for (Eigen::Index i = 0; i < total; ++i) p.owned[std::size_t(i)] = owned_cell(index_of(p.cloud.points(i, axis), 1.0));
  std::vector<std::int64_t> owned_total{std::int64_t(std::count(p.owned.begin(), p.owned.end(), 1))};
  sum_over(p, owned_total);
  p.mls_points = owned_total[0];
  p.mean_count = 1.0;
  p.binned = false;
  clock.lap("read");
}

}  // namespace

Reconstruction reconstruct_file_share(const std::filesystem::path& path, const ReconstructOptions& options,
                                      BrickShare* share, const ReconstructProgress& progress,
                                      BrickResume* resume) {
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
  // Slabs: each process reads its 1/count of the file and the points travel to their slabs.
  const bool slabs_wanted = share && share->count > 1 && stream.has_normals() && options.mesher == Mesher::marching_cubes;
  if (share && share->count > 1 &&
      (!share->sum_over_processes || (slabs_wanted && (!share->min_over_processes || !share->exchange))))
    throw std::invalid_argument("reconstruct_file_share: " + std::to_string(share->count) +
                                " processes need share.sum_over_processes" +
                                (slabs_wanted ? ", min_over_processes and exchange" : ""));
  Prepared p;
  p.input_points = n;
  // Pass 1: the bounding box and the noise's sample (every s-th point of the file, by index);
  // over slabs each process reads its range and the processes share both.
  PointRange mine = slabs_wanted ? range_of(n, share->index, share->count) : PointRange{0, n};
  std::vector<double> sample;
  auto [lo, hi] = stream_bounds(stream, mine, progress, noise_stride(n), options.adapt_to_noise ? &sample : nullptr);
  if (slabs_wanted) {
    std::vector<double> low_high{lo[0], lo[1], lo[2], -hi[0], -hi[1], -hi[2]};
    share->min_over_processes(low_high);
    lo = Eigen::Vector3d(low_high[0], low_high[1], low_high[2]);
    hi = -Eigen::Vector3d(low_high[3], low_high[4], low_high[5]);
    if (options.adapt_to_noise) {
      // Every process gets the whole sample, in file order (the ranges ascend with the index).
      const char* bytes = reinterpret_cast<const char*>(sample.data());
      const std::vector<char> all =
          share->exchange(std::vector<std::vector<char>>(std::size_t(share->count),
                                                         std::vector<char>(bytes, bytes + sample.size() * sizeof(double))));
      sample.resize(all.size() / sizeof(double));
      std::memcpy(sample.data(), all.data(), all.size());
    }
  }
  clock.lap("read-bounds");
  const Grid3 grid = make_grid(lo, hi, options.resolution, options.margin_fraction);
  set_bounds(p, lo, hi);
  if (options.adapt_to_noise) {
    plan_noise(Eigen::Map<const Points>(sample.data(), Eigen::Index(sample.size() / 3), 3), grid, options, p);
    clock.lap("noise");
  }
  // Noisy input is averaged over the whole cloud before any split: its processes all read
  // everything and take bricks b % count.
  const bool slabs = slabs_wanted && !p.noise_adapted;
  if (!slabs) mine = {0, n};
  if (share && share->count > 1) p.share = share;
  if (slabs) {
    prepare_slab(stream, mine, grid, options, *share, progress, p, clock);
  } else {
    // Noisy input: read whole and averaged (the binning then sees a thin surface).
    PointCloud projected;
    if (p.noise_adapted) {
      stream.seek(0);
      projected = averaged(stream.read(n), p);
      clock.lap("read-average");
    }
    if (options.bin_voxels > 0) {
      // Pass 2: binning.
      PointBins bins = make_bins(grid, options);
      if (p.noise_adapted) bins.add(projected);
      else for_each_chunk(stream, "read-bin", progress, [&](const PointCloud& chunk) { bins.add(chunk); });
      if (binning_pays(n, bins.cells(), options)) {
        BinnedCloud b = bins.representatives();
        p.cloud = std::move(b.cloud);
        p.counts = std::move(b.counts);
        p.mean_count = double(n) / double(std::max<Eigen::Index>(1, p.cloud.points.rows()));
        p.binned = true;
      }
      clock.lap("read-bin");
    }
    if (!p.binned && p.noise_adapted) {
      p.cloud = std::move(projected);
    } else if (!p.binned) {
      // Sparser than the grid: MLS uses every point, read whole.
      stream.seek(0);
      p.cloud = stream.read(n);
      clock.lap("read");
    }
    p.mls_points = p.cloud.points.rows();
    p.share = nullptr;  // every process holds every point: nothing to sum
    if (share) share->points_kept = share->points_read = n;
  }
  if (p.mls_points < 3)
    throw std::invalid_argument("reconstruct: " + path.string() + " has fewer than 3 usable points");
  require_memory_for(p, options);
  orient(p, options, clock);
  mls_from_prepared(p, grid, options, progress, clock, r, share, resume);
  return r;
}

}  // namespace vc3d::geometry
