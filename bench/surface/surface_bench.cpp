// bench/surface: time and quality of MLS (degrees 0/1/2 at resolutions 64/128/256, narrow band
// and, as the naive baseline, the dense grid) and of every reference method, on the bunny against
// the scanned mesh, in one run. Prints JSON on stdout; ratios are against CGAL's Poisson and the
// dense grid measured in the same run.
#include <chrono>
#include <filesystem>
#include <iostream>

#include <nlohmann/json.hpp>

#include "tool_main.h"
#include "vc3d/geometry/mesh_quality.h"
#include "vc3d/geometry/ply_io.h"
#include "vc3d/geometry/reconstruct.h"

namespace g = vc3d::geometry;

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
  return vc3d::tools::tool_main(app, argc, argv, [&] {
    const int used_threads = vc3d::tools::configure_threads(threads);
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
      for (int d = 0; d <= 2; ++d) {
        g::ReconstructOptions o;
        o.mls.degree = d;
        o.resolution = res;
        run("mls-d" + std::to_string(d) + "-res" + std::to_string(res), o);
      }
    for (int d : {1, 2}) {
      g::ReconstructOptions o;
      o.mls.degree = d;
      o.trim_factor = 3;  // drop triangles farther than 3 point spacings from the data
      run("mls-d" + std::to_string(d) + "-res128-trim3", o);
    }
    nlohmann::json dense;
    if (!quick) {
      g::ReconstructOptions o;
      o.mls.narrow_band = false;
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
