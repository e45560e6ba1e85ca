// vc3d-reconstruct: one surface reconstruction of a point cloud, with pictures and metrics.
#include <iostream>

#include "surface_run.h"
#include "tool_main.h"
#include "vc3d/geometry/point_io.h"
#include "vc3d/geometry/reconstruct_memory.h"

int main(int argc, char** argv) {
  namespace g = vc3d::geometry;
  const vc3d::tools::surface::World world = vc3d::tools::surface::join_world(argc, argv);
  CLI::App app{"vc3d-reconstruct: reconstructs a surface from an oriented point cloud (MLS or a "
               "reference method) and writes mesh.ply (or .obj/.off), constraints.ply, PNGs and metrics.json", "vc3d-reconstruct"};
  vc3d::tools::CommonOptions opts;
  vc3d::tools::add_common_options(app, opts, /*config_required=*/false, /*output_required=*/true);
  std::string input, reference, method = "mls", mesher = "marching-cubes", format = "ply";
  int degree = 1, resolution = 128;
  app.add_option("--input", input,
                 "Point cloud: .ply (ASCII or binary, any size: binary files are streamed), .pcd, "
                 ".xyz, .pwn, .off or .obj, by extension; default: the shipped bunny");
  app.add_option("--degree", degree, "MLS polynomial degree: 0, 1 or 2")->check(CLI::Range(0, 2));
  app.add_option("--resolution", resolution,
                 "Voxels along the grid's longest side (MLS runs in bricks: memory grows with the "
                 "surface, not with resolution^3)")->check(CLI::Range(2, 4096));
  app.add_option("--method", method, "mls | cgal-poisson | pcl-poisson | pcl-greedy | pcl-mls-greedy");
  app.add_option("--mesher", mesher, "marching-cubes | cgal (MLS only)");
  app.add_option("--reference", reference, "Reference mesh (.ply, .off or .obj) for the quality metrics");
  app.add_option("--format", format, "Mesh file format: ply (float32 binary, vertex normals) | obj | off");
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
    // What the reconstruction will need, from the point count: refused here, before anything is
    // written, when it exceeds the available memory.
    g::require_reconstruct_memory(options, header.size(), header.has_normals());
    // Inputs and options are valid: claim the folder (lock, --overwrite rule, config.yaml).
    if (world.rank == 0) vc3d::tools::begin_run(opts, config);
    if (world.rank == 0)
      std::cerr << "vc3d-reconstruct: " << header.size() << " points in " << in << ", method " << method << ", "
                << world.size << " process(es) x " << threads << " threads\n";
    const auto out = vc3d::tools::surface::run_and_write_file(in, options, ref ? &*ref : nullptr, quality,
                                                              opts.output_dir, image_size, "vc3d-reconstruct", world,
                                                              mesh_format);
    if (world.rank != 0) return 0;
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
