// vc3d-sample-mesh: oriented point samples of a mesh (area-uniform, seeded), optionally noisy and
// with outliers: the large inputs of the scan-scale benchmarks, reproducible from a shipped mesh.
#include <cmath>
#include <iostream>
#include <random>

#include "tool_main.h"
#include "vc3d/geometry/mesh_quality.h"
#include "vc3d/geometry/offset_constraints.h"
#include "vc3d/geometry/point_io.h"

int main(int argc, char** argv) {
  namespace g = vc3d::geometry;
  CLI::App app{"vc3d-sample-mesh: writes area-uniform samples of a mesh with their face normals as a "
               "points file (positions, normals; binary float PLY, PCD, XYZ, ... by extension), with optional Gaussian noise on positions, "
               "jittered normals and uniform outliers in the bounding box; seeded",
               "vc3d-sample-mesh"};
  vc3d::tools::CommonOptions opts;
  vc3d::tools::add_common_options(app, opts, /*config_required=*/false, /*output_required=*/false);
  std::string input, output;
  long long points = 1000000;
  double noise = 0, normal_noise = 0, outliers = 0;
  std::uint32_t seed = 1;
  app.add_option("--input", input, "Mesh to sample (.ply, .off or .obj)")->required();
  app.add_option("--points", points, "Number of samples")->check(CLI::Range(1LL, 2000000000LL));
  app.add_option("--noise", noise,
                 "Standard deviation of Gaussian noise on each coordinate, as a fraction of the "
                 "bounding-box diagonal (0.001: 0.1%)")->check(CLI::Range(0.0, 1.0));
  app.add_option("--normal-noise", normal_noise,
                 "Standard deviation of Gaussian noise added to each normal component before "
                 "renormalising")->check(CLI::Range(0.0, 10.0));
  app.add_option("--outliers", outliers,
                 "Fraction of samples replaced by uniform points in the bounding box (0.01: 1%)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--seed", seed, "Seed of the sampler");
  app.add_option("--output", output, "Output points, format by extension: .ply (binary float32), .pcd, .xyz, .pwn, .off or .obj")->required();
  return vc3d::tools::tool_main(app, argc, argv, [&] {
    vc3d::tools::configure_threads(opts.threads);
    if (points > 2147483647LL)
      throw vc3d::tools::UsageError("--points = " + std::to_string(points) + "; expected at most 2147483647");
    (void)g::file_format_of(output);  // a bad extension fails before the work
    const g::TriangleMesh mesh = g::read_mesh(input);
    g::PointCloud cloud;
    std::cerr << "vc3d-sample-mesh: " << points << " samples of " << mesh.faces.rows() << " triangles\n";
    g::sample_mesh(mesh, int(points), seed, cloud.points, cloud.normals);
    const Eigen::RowVector3d lo = mesh.vertices.colwise().minCoeff(), hi = mesh.vertices.colwise().maxCoeff();
    const double sigma = noise * (hi - lo).norm();
    std::mt19937_64 rng(seed ^ 0x9e3779b97f4a7c15ULL);
    std::normal_distribution<double> gauss(0.0, 1.0);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    for (Eigen::Index i = 0; i < cloud.points.rows(); ++i) {
      if (outliers > 0 && unit(rng) < outliers) {
        for (int k = 0; k < 3; ++k) cloud.points(i, k) = lo[k] + unit(rng) * (hi[k] - lo[k]);
      } else if (sigma > 0) {
        for (int k = 0; k < 3; ++k) cloud.points(i, k) += sigma * gauss(rng);
      }
      if (normal_noise > 0) {
        Eigen::RowVector3d n = cloud.normals.row(i);
        for (int k = 0; k < 3; ++k) n[k] += normal_noise * gauss(rng);
        const double len = n.norm();
        if (len > 0) cloud.normals.row(i) = n / len;
      }
    }
    g::write_points(output, cloud);
    std::cerr << "vc3d-sample-mesh: wrote " << output << "\n";
    return 0;
  });
}
