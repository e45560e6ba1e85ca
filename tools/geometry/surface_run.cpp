#include "surface_run.h"

#include <sys/resource.h>

#include <fstream>
#include <memory>
#include <utility>

#include "progress.h"
#include "surface_render.h"
#include "vc3d/common/atomic_file.h"
#include "vc3d/common/input_error.h"
#include "vc3d/common/interrupt.h"
#include "vc3d/geometry/point_io.h"
#include "vc3d/geometry/vertex_normals.h"

namespace vc3d::tools::surface {

namespace {

// The metrics.json key of each MeshQuality field (to_json and quality_from_json).
const std::pair<const char*, double geometry::MeshQuality::*> kQualityKeys[] = {
    {"chamfer", &geometry::MeshQuality::chamfer},
    {"chamfer_rel_diagonal", &geometry::MeshQuality::chamfer_rel},
    {"accuracy", &geometry::MeshQuality::accuracy},
    {"completeness", &geometry::MeshQuality::completeness},
    {"hausdorff", &geometry::MeshQuality::hausdorff},
    {"hausdorff_rel_diagonal", &geometry::MeshQuality::hausdorff_rel},
    {"fscore", &geometry::MeshQuality::fscore},
    {"precision", &geometry::MeshQuality::precision},
    {"recall", &geometry::MeshQuality::recall},
    {"fscore_tau", &geometry::MeshQuality::tau},
    {"normal_consistency", &geometry::MeshQuality::normal_consistency},
    {"signed_offset", &geometry::MeshQuality::signed_offset},
    {"reference_diagonal", &geometry::MeshQuality::diagonal}};

}  // namespace

nlohmann::json to_json(const geometry::MeshQuality& q) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [key, field] : kQualityKeys) j[key] = q.*field;
  return j;
}

geometry::MeshQuality quality_from_json(const nlohmann::json& j) {
  geometry::MeshQuality q;
  for (const auto& [key, field] : kQualityKeys) q.*field = j.at(key).get<double>();
  return q;
}

void write_json(const std::filesystem::path& path, const nlohmann::json& json) {
  write_text_atomically(path, json.dump(2) + "\n");
}

std::int64_t peak_rss_bytes() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return std::int64_t(usage.ru_maxrss) * 1024;
}

RunOutputs run_and_write(const geometry::PointCloud& cloud, const geometry::ReconstructOptions& options,
                         const geometry::TriangleMesh* reference,
                         const geometry::MeshQualityOptions& quality_options,
                         const std::filesystem::path& out_dir, int image_size) {
  return write_outputs(geometry::reconstruct(cloud, options), &cloud, options, reference, quality_options,
                       out_dir, image_size);
}

RunOutputs run_and_write_file(const std::filesystem::path& input, const geometry::ReconstructOptions& options,
                              const geometry::TriangleMesh* reference,
                              const geometry::MeshQualityOptions& quality_options,
                              const std::filesystem::path& out_dir, int image_size, const std::string& label,
                              const World& world, geometry::FileFormat mesh_format,
                              geometry::BrickResume* resume) {
  std::unique_ptr<Progress> bar;
  std::string stage;
  const auto progress = [&](const std::string& name, std::int64_t done, std::int64_t total) {
    if (name != stage) {
      if (bar) bar->finish();
      stage = name;
      bar = std::make_unique<Progress>(label + ": " + name, std::size_t(total));
    }
    bar->update(std::size_t(done));
  };
  std::vector<RankReport> reports;
  geometry::Reconstruction r;
  {
    // A first signal stops the brick loop at a brick boundary (the loop polls it); outside the
    // loop, and for runs without `resume`, a signal ends the process at once.
    std::optional<vc3d::InterruptibleScope> interruptible;
    if (resume) {
      interruptible.emplace();
      resume->stop = [] { return vc3d::interrupt_requested(); };
    }
    r = reconstruct_shared(world, input, options, progress, reports, resume);
  }
  if (bar) bar->finish();
  if (world.rank != 0 || (resume && resume->stopped)) return RunOutputs{};
  RunOutputs out =
      write_outputs(std::move(r), nullptr, options, reference, quality_options, out_dir, image_size, mesh_format);
  out.metrics["ranks"] = world.size;
  nlohmann::json per_rank = nlohmann::json::array();
  for (const RankReport& q : reports)
    per_rank.push_back({{"bricks", q.bricks},
                        {"seconds", q.seconds},
                        {"peak_rss_bytes", q.peak_rss},
                        {"points_read", q.points_read},
                        {"points_kept", q.points_kept},
                        {"brick_layers", {q.first_layer, q.end_layer}}});
  out.metrics["per_rank"] = per_rank;
  write_json(out_dir / "metrics.json", out.metrics);
  return out;
}

RunOutputs write_outputs(geometry::Reconstruction reconstruction, const geometry::PointCloud* cloud,
                         const geometry::ReconstructOptions& options, const geometry::TriangleMesh* reference,
                         const geometry::MeshQualityOptions& quality_options,
                         const std::filesystem::path& out_dir, int image_size, geometry::FileFormat mesh_format) {
  namespace g = geometry;
  RunOutputs out;
  out.reconstruction = std::move(reconstruction);
  const g::Reconstruction& r = out.reconstruction;
  if (r.mesh.faces.rows() == 0) throw std::runtime_error("the reconstruction has no triangles");
  std::filesystem::create_directories(out_dir);
  if (!r.mesh.has_normals()) out.reconstruction.mesh.normals = g::vertex_normals(r.mesh);
  g::write_mesh(out_dir / ("mesh." + g::to_string(mesh_format)), r.mesh);

  // Constraints (for reference methods too, so every run shows its input the same way).
  g::OffsetConstraints constraints = r.constraints;
  if (constraints.points.rows() == 0 && cloud) {
    g::PointCloud oriented = *cloud;
    if (!oriented.has_normals()) oriented.normals = g::estimate_normals(cloud->points, options.normals);
    constraints = g::make_offset_constraints(oriented, options.constraints);
  }
  const g::Points& framed = constraints.points.rows() > 0 ? constraints.points : r.mesh.vertices;
  if (constraints.points.rows() > 0) {
    g::PointCloud coloured;
    coloured.points = constraints.points;
    coloured.colours.resize(constraints.points.rows(), 3);
    coloured.quality = constraints.values;
    const double scale = std::max(constraints.values.cwiseAbs().maxCoeff(), 1e-300);
    for (Eigen::Index i = 0; i < constraints.points.rows(); ++i)
      coloured.colours.row(i) = diverging_colour(constraints.values(i) / scale).transpose();
    g::write_ply_points(out_dir / "constraints.ply", coloured);
  }
  const View view = frame(framed, image_size);
  if (constraints.points.rows() > 0) {
    cv::Mat cimg = render_values(constraints.points, constraints.values, view);
    label(cimg, "constraints: blue -eps, grey 0, red +eps");
    write_png(out_dir / "constraints.png", cimg);
  }
  cv::Mat mimg = render_mesh(r.mesh, view);
  std::string title = g::to_string(options.method);
  if (options.method == g::SurfaceMethod::mls)
    title += " degree " + std::to_string(options.mls.degree) +
             (options.mls.degree == 1 && options.mls.basis == g::MlsBasis::sphere ? " (sphere)" : "") + ", " +
             g::to_string(options.mesher) +
             ", res " + std::to_string(options.resolution);
  label(mimg, title);
  write_png(out_dir / "mesh.png", mimg);

  nlohmann::json m;
  m["method"] = g::to_string(options.method);
  m["input_points"] = r.input_points;
  m["normals_estimated"] = r.normals_estimated;
  m["normals_flipped"] = r.normals_flipped;
  m["triangles"] = r.mesh.faces.rows();
  m["vertices"] = r.mesh.vertices.rows();
  m["boundary_edges"] = g::count_boundary_edges(r.mesh);
  if (options.method == g::SurfaceMethod::mls) {
    m["mesher"] = g::to_string(options.mesher);
    m["degree"] = options.mls.degree;
    m["basis"] = g::to_string(options.mls.basis);
    m["basis_terms"] = g::mls_basis_size(options.mls);
    m["resolution"] = options.resolution;
    m["voxel_size"] = r.grid.voxel_size;
    m["voxel_count"] = {{"x", r.grid.cells.x()}, {"y", r.grid.cells.y()}, {"z", r.grid.cells.z()},
                        {"total", r.grid.voxel_count()}};
    m["grid_origin"] = {r.grid.origin.x(), r.grid.origin.y(), r.grid.origin.z()};
    m["support_radius"] = r.mls_stats.radius;
    m["mls_points"] = r.mls_points;
    m["binned"] = r.binned;
    m["outliers"] = r.outliers;
    m["noise"] = {{"estimated", r.noise}, {"adapted", r.noise_adapted}};
    m["bricks"] = {{"cells", options.brick_cells}, {"with_band", r.bricks}};
    m["trim_factor"] = options.trim_factor;
    m["narrow_band"] = {{"active_blocks", r.mls_stats.active_blocks},
                        {"total_blocks", r.mls_stats.total_blocks},
                        {"evaluated_vertices", r.mls_stats.evaluated_vertices},
                        {"grid_vertices", r.grid.vertex_count()},
                        {"outside_vertices", r.mls_stats.outside_vertices}};
    m["epsilon"] = {{"initial", r.constraints.initial_epsilon},
                    {"min", r.constraints.epsilon.minCoeff()},
                    {"mean", r.constraints.epsilon.mean()}};
  }
  nlohmann::json stages = nlohmann::json::object();
  for (const auto& s : r.stages) stages[s.name] = s.seconds;
  m["time_s"] = stages;
  m["total_time_s"] = r.total_seconds;
  m["ranks"] = 1;
  m["peak_rss_bytes"] = peak_rss_bytes();
  if (reference) {
    out.quality = g::mesh_quality(r.mesh, *reference, quality_options);
    m["quality"] = to_json(*out.quality);
    m["quality"]["samples_per_mesh"] = quality_options.samples;
  }
  write_json(out_dir / "metrics.json", m);
  out.metrics = m;
  return out;
}

RunOutputs read_outputs(const std::filesystem::path& out_dir) {
  namespace g = geometry;
  const std::filesystem::path metrics_path = out_dir / "metrics.json";
  RunOutputs out;
  try {
    std::ifstream in(metrics_path);
    if (!in) throw InputError(metrics_path.string() + ": cannot be read");
    out.metrics = nlohmann::json::parse(in);
    const nlohmann::json& m = out.metrics;
    g::Reconstruction& r = out.reconstruction;
    r.mesh = g::read_ply_mesh(out_dir / "mesh.ply");
    if (r.mesh.faces.rows() != m.at("triangles").get<Eigen::Index>())
      throw InputError((out_dir / "mesh.ply").string() + " holds " + std::to_string(r.mesh.faces.rows()) +
                       " triangles; metrics.json records " + m.at("triangles").dump());
    if (std::filesystem::exists(out_dir / "constraints.ply")) {
      const g::PointCloud c = g::read_ply_points(out_dir / "constraints.ply");
      r.constraints.points = c.points;
      r.constraints.values = c.quality;
    }
    r.input_points = m.at("input_points").get<std::int64_t>();
    r.normals_estimated = m.at("normals_estimated").get<bool>();
    r.normals_flipped = m.at("normals_flipped").get<bool>();
    if (m.contains("voxel_size")) {  // MLS
      r.grid.voxel_size = m.at("voxel_size").get<double>();
      const auto& cells = m.at("voxel_count");
      r.grid.cells = {cells.at("x").get<int>(), cells.at("y").get<int>(), cells.at("z").get<int>()};
      const auto& origin = m.at("grid_origin");
      r.grid.origin = {origin.at(0).get<double>(), origin.at(1).get<double>(), origin.at(2).get<double>()};
      r.mls_stats.radius = m.at("support_radius").get<double>();
      r.mls_points = m.at("mls_points").get<std::int64_t>();
      r.binned = m.at("binned").get<bool>();
      if (m.contains("noise")) {
        r.noise = m.at("noise").at("estimated").get<double>();
        r.noise_adapted = m.at("noise").at("adapted").get<bool>();
      }
      r.outliers = m.value("outliers", std::int64_t(0));
      r.bricks = m.at("bricks").at("with_band").get<std::int64_t>();
      const auto& band = m.at("narrow_band");
      r.mls_stats.active_blocks = band.at("active_blocks").get<std::int64_t>();
      r.mls_stats.total_blocks = band.at("total_blocks").get<std::int64_t>();
      r.mls_stats.evaluated_vertices = band.at("evaluated_vertices").get<std::int64_t>();
      r.mls_stats.outside_vertices = band.at("outside_vertices").get<std::int64_t>();
      r.constraints.initial_epsilon = m.at("epsilon").at("initial").get<double>();
    }
    for (const auto& [name, seconds] : m.at("time_s").items()) r.stages.push_back({name, seconds.get<double>()});
    r.total_seconds = m.at("total_time_s").get<double>();
    if (m.contains("quality")) out.quality = quality_from_json(m.at("quality"));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(metrics_path.string() + ": " + e.what());
  }
  return out;
}

}  // namespace vc3d::tools::surface

#include "config.h"

namespace vc3d::tools::surface {

void read_reconstruct_options(Config& config, geometry::ReconstructOptions& o) {
  namespace g = geometry;
  o.mls.weight = g::parse_mls_weight(config.get<std::string>("mls.weight", g::to_string(o.mls.weight)));
  o.mls.neighbours = g::parse_mls_neighbours(config.get<std::string>("mls.neighbours", g::to_string(o.mls.neighbours)));
  o.mls.basis = g::parse_mls_basis(config.get<std::string>("mls.basis", g::to_string(o.mls.basis)));
  o.mls.radius = config.get<double>("mls.radius", o.mls.radius);
  o.mls.radius_spacing_factor = config.get<double>("mls.radius_spacing_factor", o.mls.radius_spacing_factor);
  o.mls.k = config.get<int>("mls.k", o.mls.k);
  o.mls.min_neighbours = config.get<int>("mls.min_neighbours", o.mls.min_neighbours);
  o.mls.regularisation = config.get<double>("mls.regularisation", o.mls.regularisation);
  o.mls.outside_value = config.get<double>("mls.outside_value", o.mls.outside_value);
  o.mls.narrow_band = config.get<bool>("mls.narrow_band", o.mls.narrow_band);
  o.mls.band_voxels = config.get<double>("mls.band_voxels", o.mls.band_voxels);
  o.mls.block_size = config.get<int>("mls.block_size", o.mls.block_size);
  o.constraints.initial_epsilon = config.get<double>("constraints.initial_epsilon", o.constraints.initial_epsilon);
  o.constraints.max_halvings = config.get<int>("constraints.max_halvings", o.constraints.max_halvings);
  o.margin_fraction = config.get<double>("grid.margin_fraction", o.margin_fraction);
  o.trim_factor = config.get<double>("trim_factor", o.trim_factor);
  o.brick_cells = config.get<int>("brick_cells", o.brick_cells);
  o.bin_voxels = config.get<double>("bin_voxels", o.bin_voxels);
  o.bin_min_points = config.get<double>("bin_min_points", o.bin_min_points);
  o.halo_voxels = config.get<double>("halo_voxels", o.halo_voxels);
  o.outlier_neighbours = config.get<int>("outlier_neighbours", o.outlier_neighbours);
  o.flip_inward_normals = config.get<bool>("flip_inward_normals", o.flip_inward_normals);
  o.adapt_to_noise = config.get<bool>("adapt_to_noise", o.adapt_to_noise);
  o.marching_cubes.mesh_tiles = config.get<bool>("marching_cubes.mesh_tiles", o.marching_cubes.mesh_tiles);
  o.marching_cubes.iso_value = config.get<double>("marching_cubes.iso_value", o.marching_cubes.iso_value);
  o.cgal_mesher.angle_bound = config.get<double>("cgal_mesher.angle_bound", o.cgal_mesher.angle_bound);
  o.cgal_mesher.radius_bound = config.get<double>("cgal_mesher.radius_bound", o.cgal_mesher.radius_bound);
  o.cgal_mesher.distance_bound = config.get<double>("cgal_mesher.distance_bound", o.cgal_mesher.distance_bound);
  o.reference.cgal_poisson_spacing_factor =
      config.get<double>("reference.cgal_poisson_spacing_factor", o.reference.cgal_poisson_spacing_factor);
  o.reference.pcl_poisson_depth = config.get<int>("reference.pcl_poisson_depth", o.reference.pcl_poisson_depth);
  o.reference.greedy_radius_factor = config.get<double>("reference.greedy_radius_factor", o.reference.greedy_radius_factor);
  o.reference.mls_radius_factor = config.get<double>("reference.mls_radius_factor", o.reference.mls_radius_factor);
  o.normals.k = config.get<int>("normals.k", o.normals.k);
  o.normals.orientation_k = config.get<int>("normals.orientation_k", o.normals.orientation_k);
}

}  // namespace vc3d::tools::surface
