// bench/surface: time and quality of MLS (degrees 0/1/2 at resolutions 64/128/256, narrow band
// and, as the naive baseline, the dense grid) and of every reference method, on the bunny against
// the scanned mesh, in one run. Prints JSON on stdout; ratios are against CGAL's Poisson and the
// dense grid measured in the same run.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <random>
#include <sstream>

#include <nanoflann.hpp>
#include <nlohmann/json.hpp>

#include "tool_main.h"
#include "vc3d/geometry/mesh_quality.h"
#include "vc3d/geometry/offset_constraints.h"
#include "vc3d/geometry/ply_io.h"
#include "vc3d/geometry/reconstruct.h"

namespace g = vc3d::geometry;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// A bare nanoflann kd-tree over the input: the floor of the constraint step, which needs one
// nearest-neighbour query per offset point (3N of them) over the same tree.
struct BareTree {
  const g::Points& points;
  std::size_t kdtree_get_point_count() const { return std::size_t(points.rows()); }
  double kdtree_get_pt(std::size_t i, std::size_t d) const { return points(Eigen::Index(i), Eigen::Index(d)); }
  template <class Box>
  bool kdtree_get_bbox(Box&) const { return false; }
};
using BareIndex = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, BareTree>, BareTree, 3>;

// Two concentric spheres 1% of the radius apart (a thin feature, so eps must shrink where the
// first offset exceeds the gap), n points in all, outward normals; seeded.
g::PointCloud two_spheres(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  g::PointCloud c;
  c.points.resize(n, 3);
  c.normals.resize(n, 3);
  for (int i = 0; i < n; ++i) {
    Eigen::RowVector3d d(gauss(rng), gauss(rng), gauss(rng));
    d.normalize();
    c.normals.row(i) = d;
    c.points.row(i) = (i % 2 ? 1.0 : 0.99) * d;
  }
  return c;
}

// Offset constraints at each size against the bare kd-tree's 3N queries, and the validity of every
// eps (each offset point's nearest input point is its own point, ties allowed).
nlohmann::json constraint_scaling(const std::vector<int>& sizes) {
  nlohmann::json rows = nlohmann::json::array();
  for (int n : sizes) {
    const g::PointCloud cloud = two_spheres(n, 11);
    // The first offset reconstruct uses: min(1% of the diagonal, half the automatic support of
    // 5 mean spacings), so a query's neighbourhood holds a bounded number of points at any N.
    g::ReconstructOptions defaults;
    const double spacing = g::mean_point_spacing(cloud.points);
    g::OffsetConstraintOptions o;
    o.initial_epsilon = g::initial_offset(g::bounding_box_diagonal(cloud.points),
                                          defaults.mls.radius_spacing_factor * spacing);
    auto t0 = std::chrono::steady_clock::now();
    const g::OffsetConstraints c = g::make_offset_constraints(cloud, o);
    const double constraints_s = seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    const BareTree adaptor{cloud.points};
    BareIndex index(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
    index.buildIndex();
    std::int64_t invalid = 0;
    for (Eigen::Index i = 0; i < c.points.rows(); ++i) {
      std::size_t nearest = 0;
      double d2 = 0;
      nanoflann::KNNResultSet<double, std::size_t> result(1);
      result.init(&nearest, &d2);
      const double q[3] = {c.points(i, 0), c.points(i, 1), c.points(i, 2)};
      index.findNeighbors(result, q, nanoflann::SearchParams(10));
      const Eigen::Index own = i % n;  // constraints in three blocks: p, p + eps n, p - eps n
      const double own_d2 = (c.points.row(i) - cloud.points.row(own)).squaredNorm();
      if (own_d2 > d2 * (1 + 1e-12) + 1e-300) ++invalid;
    }
    const double tree_s = seconds_since(t0);
    const double nlogn = double(n) * std::log2(double(n));
    rows.push_back({{"points", n},
                    {"constraints_s", constraints_s},
                    {"bare_kdtree_3n_queries_s", tree_s},
                    {"ratio_to_bare_kdtree", constraints_s / tree_s},
                    {"constraints_ns_per_n_log2_n", 1e9 * constraints_s / nlogn},
                    {"initial_epsilon", o.initial_epsilon},
                    {"mean_epsilon", c.epsilon.mean()},
                    {"offsets_whose_nearest_point_is_not_their_own", invalid}});
    std::cerr << "vc3d-bench-surface: constraints of " << n << " points: " << constraints_s << " s ("
              << constraints_s / tree_s << "x the bare kd-tree's 3N queries)\n";
  }
  return rows;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vc3d-bench-surface: MLS and reference reconstructions, time against quality (JSON)", "vc3d-bench-surface"};
  std::string input = (std::filesystem::path(VC3D_DATA_DIR) / "bunny/bunny_3dvc_hw2_normals.ply").string();
  std::string reference =
      (std::filesystem::path(VC3D_SHARED_DATA_DIR) / "bunny/stanford_reconstruction/bun_zipper.ply").string();
  int threads = 0, samples = 50000;
  bool quick = false;
  app.add_option("--input", input, "Oriented point cloud PLY");
  app.add_option("--reference", reference, "Reference mesh PLY");
  app.add_option("--threads", threads, "Threads (0: all cores)");
  app.add_option("--samples", samples, "Quality samples per mesh");
  app.add_flag("--quick", quick, "Resolutions 64 and 128 only, no dense baseline");
  std::string constraint_sizes;
  app.add_option("--constraint-scaling", constraint_sizes,
                 "Only time the offset-constraint step on two close spheres of these sizes (e.g. "
                 "100000,500000) against a bare kd-tree's queries, and check every epsilon");
  return vc3d::tools::tool_main(app, argc, argv, [&] {
    const int used_threads = vc3d::tools::configure_threads(threads);
    if (!constraint_sizes.empty()) {
      std::vector<int> sizes;
      std::stringstream list(constraint_sizes);
      for (std::string item; std::getline(list, item, ',');) {
        const int n = std::stoi(item);
        if (n < 10) throw vc3d::tools::UsageError("--constraint-scaling size " + item + "; expected >= 10");
        sizes.push_back(n);
      }
      nlohmann::json out{{"benchmark", "surface-constraint-scaling"}, {"threads", used_threads},
                         {"rows", constraint_scaling(sizes)}};
      std::cout << out.dump(2) << std::endl;
      return 0;
    }
    const g::PointCloud cloud = g::read_ply_points(input);
    const g::TriangleMesh ref = g::read_ply_mesh(reference);
    g::MeshQualityOptions qo;
    qo.samples = samples;
    nlohmann::json runs = nlohmann::json::array();
    auto run = [&](const std::string& name, const g::ReconstructOptions& o) -> nlohmann::json {
      std::cerr << "vc3d-bench-surface: " << name << "\n";
      nlohmann::json j{{"name", name}, {"method", g::to_string(o.method)}};
      try {
        const g::Reconstruction r = g::reconstruct(cloud, o);
        const g::MeshQuality q = g::mesh_quality(r.mesh, ref, qo);
        j["time_s"] = r.total_seconds;
        for (const auto& s : r.stages) j["stages_s"][s.name] = s.seconds;
        j["triangles"] = r.mesh.faces.rows();
        j["chamfer"] = q.chamfer;
        j["chamfer_rel_diagonal"] = q.chamfer_rel;
        j["hausdorff"] = q.hausdorff;
        j["fscore_1pct"] = q.fscore;
        j["normal_consistency"] = q.normal_consistency;
        if (o.method == g::SurfaceMethod::mls) {
          j["degree"] = o.mls.degree;
          j["basis_terms"] = g::mls_basis_size(o.mls);
          j["resolution"] = o.resolution;
          j["voxel_size"] = r.grid.voxel_size;
          j["narrow_band"] = o.mls.narrow_band;
          j["evaluated_vertices"] = r.mls_stats.evaluated_vertices;
          j["grid_vertices"] = r.grid.vertex_count();
        }
      } catch (const std::runtime_error& e) {
        j["error"] = e.what();
      }
      runs.push_back(j);
      return j;
    };
    const std::vector<int> resolutions = quick ? std::vector<int>{64, 128} : std::vector<int>{64, 128, 256};
    for (int res : resolutions)
      for (int d = 0; d <= 3; ++d) {  // 3: degree 1 with the sphere term
        g::ReconstructOptions o;
        o.mls.degree = d == 3 ? 1 : d;
        o.mls.basis = d == 3 ? g::MlsBasis::sphere : g::MlsBasis::polynomial;
        o.resolution = res;
        run(d == 3 ? "mls-d1-sphere-res" + std::to_string(res) : "mls-d" + std::to_string(d) + "-res" + std::to_string(res), o);
      }
    for (int d : {1, 2}) {
      g::ReconstructOptions o;
      o.mls.degree = d;
      o.mls.basis = g::MlsBasis::polynomial;
      o.trim_factor = 3;  // drop triangles farther than 3 point spacings from the data
      run("mls-d" + std::to_string(d) + "-res128-trim3", o);
    }
    nlohmann::json dense;
    if (!quick) {
      g::ReconstructOptions o;
      o.mls.narrow_band = false;
      o.mls.basis = g::MlsBasis::polynomial;
      dense = run("mls-d1-res128-dense-grid", o);
    }
    nlohmann::json poisson;
    for (auto m : {g::SurfaceMethod::cgal_poisson, g::SurfaceMethod::pcl_poisson, g::SurfaceMethod::pcl_greedy,
                   g::SurfaceMethod::pcl_mls_greedy}) {
      g::ReconstructOptions o;
      o.method = m;
      const nlohmann::json j = run(g::to_string(m), o);
      if (m == g::SurfaceMethod::cgal_poisson) poisson = j;
    }
    // Ratios against CGAL Poisson (speed-up > 1: faster; chamfer ratio < 1: closer to the scan).
    for (auto& j : runs) {
      if (!j.contains("time_s")) continue;
      if (poisson.contains("time_s")) {
        j["speedup_vs_cgal_poisson"] = poisson["time_s"].get<double>() / j["time_s"].get<double>();
        j["chamfer_ratio_vs_cgal_poisson"] = j["chamfer"].get<double>() / poisson["chamfer"].get<double>();
      }
      if (dense.contains("time_s") && j.value("name", "") == "mls-d1-res128")
        j["speedup_vs_dense_grid"] = dense["time_s"].get<double>() / j["time_s"].get<double>();
    }
    nlohmann::json out{{"benchmark", "surface"},
                       {"input", input},
                       {"input_points", cloud.points.rows()},
                       {"reference", reference},
                       {"threads", used_threads},
                       {"quality_samples_per_mesh", samples},
                       {"runs", runs}};
    std::cout << out.dump(2) << std::endl;
    return 0;
  });
}
