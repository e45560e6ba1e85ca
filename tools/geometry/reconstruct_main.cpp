// vc3d-reconstruct: one surface reconstruction of a point cloud, with pictures and metrics.
#include <filesystem>
#include <iostream>
#include <sstream>

#include "brick_checkpoint.h"
#include "surface_run.h"
#include "tool_main.h"
#include "vc3d/common/input_error.h"
#include "vc3d/geometry/point_io.h"
#include "vc3d/geometry/reconstruct_memory.h"

namespace {

// What the finished bricks of a checkpoint depend on: the input file (path, size, time) and every
// option and config key. A resumed run must match it line for line.
std::string describe_run(const std::filesystem::path& input, const std::string& method, const std::string& mesher,
                         int degree, const std::string& basis, int resolution, const vc3d::tools::Config& config) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path absolute = fs::absolute(input, ec);
  std::ostringstream s;
  s << "input " << (ec ? input : absolute).string() << "\n"
    << "input bytes " << fs::file_size(input, ec) << "\n"
    << "input modified " << fs::last_write_time(input, ec).time_since_epoch().count() << "\n"
    << "method " << method << "\nmesher " << mesher << "\ndegree " << degree << "\nbasis " << basis << "\nresolution " << resolution << "\n"
    << config.to_yaml();
  return s.str();
}

}  // namespace

int main(int argc, char** argv) {
  namespace g = vc3d::geometry;
  const vc3d::tools::surface::World world = vc3d::tools::surface::join_world(argc, argv);
  CLI::App app{"vc3d-reconstruct: reconstructs a surface from an oriented point cloud (MLS or a "
               "reference method) and writes mesh.ply (or .obj/.off), constraints.ply, PNGs and metrics.json", "vc3d-reconstruct"};
  vc3d::tools::CommonOptions opts;
  vc3d::tools::add_common_options(app, opts, /*config_required=*/false, /*output_required=*/true);
  std::string input, reference, method = "mls", mesher = "marching-cubes", format = "ply", basis = "sphere";
  int degree = 1, resolution = 128;
  app.add_option("--input", input,
                 "Point cloud: .ply (ASCII or binary, any size: binary files are streamed), .pcd, "
                 ".xyz, .pwn, .off or .obj, by extension; default: the shipped bunny");
  app.add_option("--degree", degree, "MLS polynomial degree: 0, 1 or 2")->check(CLI::Range(0, 2));
  app.add_option("--basis", basis,
                 "MLS basis of degree 1: sphere (the plane plus |x|^2, an algebraic sphere: about a tenth of the plane's shrinkage of "
                 "curved surfaces) | polynomial (the plane alone)");
  app.add_option("--resolution", resolution,
                 "Voxels along the grid's longest side (MLS runs in bricks: memory grows with the "
                 "surface, not with resolution^3)")->check(CLI::Range(2, 4096));
  app.add_option("--method", method, "mls | cgal-poisson | pcl-poisson | pcl-greedy | pcl-mls-greedy");
  app.add_option("--mesher", mesher, "marching-cubes | cgal (MLS only)");
  app.add_option("--reference", reference, "Reference mesh (.ply, .off or .obj) for the quality metrics");
  app.add_option("--format", format, "Mesh file format: ply (float32 binary, vertex normals) | obj | off");
  bool resume = false;
  app.add_flag("--resume", resume,
               "Continue a run that a signal stopped, from <output-dir>/checkpoint.bricks: finished bricks "
               "are not evaluated again (same input and options; MLS with marching cubes, one process)");
  const int rc = vc3d::tools::tool_main(app, argc, argv, [&] {
    const int threads = vc3d::tools::configure_threads(opts.threads);
    auto config = vc3d::tools::load_config(opts, "{}");
    g::ReconstructOptions options;
    options.method = g::parse_surface_method(method);
    const g::FileFormat mesh_format = g::parse_file_format(format);
    if (mesh_format != g::FileFormat::ply && mesh_format != g::FileFormat::obj && mesh_format != g::FileFormat::off)
      throw vc3d::tools::UsageError("--format " + format + "; expected ply, obj or off");
    options.mesher = g::parse_mesher(mesher);
    options.mls.degree = degree;
    options.mls.basis = g::parse_mls_basis(basis);
    options.resolution = resolution;
    vc3d::tools::surface::read_reconstruct_options(config, options);
    g::MeshQualityOptions quality;
    quality.samples = config.get<int>("metrics.samples", quality.samples);
    quality.seed = config.get<std::uint32_t>("metrics.seed", quality.seed);
    quality.fscore_fraction = config.get<double>("metrics.fscore_fraction", quality.fscore_fraction);
    const int image_size = config.get<int>("images.size", 512);
    if (image_size < 64 || image_size > 4096)
      throw vc3d::tools::UsageError("images.size = " + std::to_string(image_size) + "; expected [64, 4096]");
    config.check_all_used();

    g::validate(options);
    const std::string in = input.empty() ? vc3d::tools::data_path("bunny/bunny_3dvc_hw2_normals.ply").string() : input;
    std::optional<g::TriangleMesh> ref;
    if (!reference.empty()) ref = g::read_mesh(reference);
    const g::PointStream header(in);  // checks the file before any work (non-PLY formats: read whole)
    if (header.size() == 0)  // e.g. a PLY of zero vertices: refused before the folder is claimed
      throw vc3d::InputError("input " + in + " holds no points; expected an oriented point cloud or a mesh's vertices");
    for (const std::string& note : header.notes()) std::cerr << "vc3d-reconstruct: " << note << "\n";
    // What the reconstruction will need, from the point count: refused here, before anything is
    // written, when it exceeds the available memory.
    g::require_reconstruct_memory(options, header.size(), header.has_normals());
    // MLS with marching cubes in one process stops at a brick boundary on SIGINT/SIGTERM and
    // keeps the finished bricks in a checkpoint; --resume skips them.
    const bool bricked = options.method == g::SurfaceMethod::mls && options.mesher == g::Mesher::marching_cubes &&
                         world.size == 1;
    const std::filesystem::path checkpoint = opts.output_dir / "checkpoint.bricks";
    const std::string description = describe_run(in, method, mesher, degree, basis, resolution, config);
    g::BrickResume bricks;
    if (resume) {
      if (!bricked)
        throw vc3d::tools::UsageError("--resume: only MLS with the marching-cubes mesher in one process stops at "
                                      "brick boundaries and resumes; this run has method " + method + ", mesher " +
                                      mesher + ", " + std::to_string(world.size) + " process(es)");
      if (!std::filesystem::exists(checkpoint))
        throw vc3d::tools::UsageError("--resume: no checkpoint at " + checkpoint.string() +
                                      " (only an interrupted run leaves one)");
      bricks.finished = vc3d::tools::surface::read_brick_checkpoint(checkpoint, description);  // bad: exit 2
    }
    // Inputs and options are valid: claim the folder (lock, --overwrite rule, config.yaml).
    vc3d::tools::RunStart start;
    start.resume = resume;
    start.resume_hint = "--resume to continue an interrupted run";
    if (world.rank == 0) vc3d::tools::begin_run(opts, config, start);
    if (resume)
      std::cerr << "vc3d-reconstruct: resuming with " << bricks.finished.size() << " finished bricks from "
                << checkpoint.string() << "\n";
    if (world.rank == 0)
      std::cerr << "vc3d-reconstruct: " << header.size() << " points in " << in << ", method " << method << ", "
                << world.size << " process(es) x " << threads << " threads\n";
    const auto out = vc3d::tools::surface::run_and_write_file(in, options, ref ? &*ref : nullptr, quality,
                                                              opts.output_dir, image_size, "vc3d-reconstruct", world,
                                                              mesh_format, bricked ? &bricks : nullptr);
    if (bricks.stopped) {
      vc3d::tools::surface::write_brick_checkpoint(checkpoint, description, bricks.finished);
      throw vc3d::tools::interrupted_with_checkpoint(
          "a brick boundary (" + std::to_string(bricks.finished.size()) + " bricks finished)", checkpoint);
    }
    if (world.rank != 0) return 0;
    // The mesh is written: the bricks are no longer needed.
    std::error_code ec;
    std::filesystem::remove(checkpoint, ec);
    if (out.reconstruction.normals_flipped)
      std::cerr << "vc3d-reconstruct: warning: the input's normals pointed inwards overall; all were flipped\n";
    std::cerr << "vc3d-reconstruct: " << out.reconstruction.mesh.faces.rows() << " triangles in "
              << out.reconstruction.total_seconds << " s";
    if (out.quality) std::cerr << ", Chamfer " << out.quality->chamfer << " (" << out.quality->chamfer_rel
                               << " of the diagonal), F-score " << out.quality->fscore;
    std::cerr << " -> " << opts.output_dir.string() << "\n";
    return 0;
  });
  // A rank that failed alone must not leave the others waiting in a collective.
  if (rc != 0 && world.size > 1) vc3d::tools::surface::abort_world(rc);
  vc3d::tools::surface::leave_world();
  return rc;
}
