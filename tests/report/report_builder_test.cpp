#include "report_builder.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <tuple>

#include <boost/test/unit_test.hpp>
#include <torch/types.h>

#include "vc3d/common/atomic_file.h"
#include "vc3d/geometry/ply_io.h"
#include "vc3d/rendering/image_io.h"
#include "test_meshes.h"

namespace fs = std::filesystem;
using namespace vc3d::report;
using vc3d::report::testing::uv_sphere;

BOOST_TEST_DONT_PRINT_LOG_VALUE(vc3d::report::Section)

namespace {

std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void write(const fs::path& p, const std::string& text) { vc3d::write_text_atomically(p, text); }

void write_cloud(const fs::path& p, int n, double offset) {
  vc3d::geometry::PointCloud c;
  c.points = vc3d::geometry::Points::Random(n, 3).array() + offset;
  vc3d::geometry::write_ply_points(p, c);
}

// Fixture runs shaped like today's tools' outputs, one folder per kind, and the course's
// reference pictures.
struct Fixture {
  fs::path root, runs, reference;
};

Fixture make_fixture(const fs::path& root) {
  fs::remove_all(root);
  torch::manual_seed(3);
  Fixture fx{root, root / "runs", root / "ta_images"};
  const fs::path r = fx.runs;
  // Problem 1: the box renders, a fit, the NeRF render / train / evaluate, both benchmarks.
  const fs::path box = r / "render" / "box";
  write(box / "command.txt", "vc3d-render --config configs/box.yaml --output-dir out\n");
  write(box / "config.yaml", "seed: 1\n");
  write(box / "machine.json", R"({"cores": 2, "cpu": "test CPU", "quick": true})");
  const auto grid = torch::rand({32, 32, 3});
  vc3d::rendering::write_png(box / "grid_vis.png", grid);
  vc3d::rendering::write_png(box / "ray_vis.png", torch::rand({32, 32, 3}));
  vc3d::rendering::write_png(box / "point_vis.png", torch::rand({32, 32, 3}));
  vc3d::rendering::write_png(box / "depth_vis.png", torch::rand({32, 32, 3}));
  vc3d::rendering::write_gif(box / "render_cube.gif", {torch::rand({16, 16, 3}), torch::rand({16, 16, 3})});
  write(box / "scene.json", R"({"threads": 2})");
  vc3d::rendering::write_png(fx.reference / "grid_vis.png", (grid + 0.05 * torch::randn({32, 32, 3})).clamp(0, 1));
  vc3d::rendering::write_png(fx.reference / "ray_vis.png", torch::rand({64, 64, 3}));  // 2x: pooled
  vc3d::rendering::write_gif(fx.reference / "render_cube.gif",
                             {torch::rand({16, 16, 3}), torch::rand({16, 16, 3}), torch::rand({16, 16, 3}),
                              torch::rand({16, 16, 3})});
  const fs::path fit = r / "render" / "train_box";
  write(fit / "command.txt", "vc3d-render --config configs/train_box.yaml --output-dir out\n");
  write(fit / "scene.json", R"({"threads": 2, "final_loss": 0.001, "sdf.center": [0.251, 0.249, 0.002],
                               "sdf.side_lengths": [2.003, 1.5, 1.497]})");
  const fs::path nerf = r / "nerf";
  write(nerf / "render" / "command.txt", "vc3d-nerf render --config configs/nerf_lego_fast.yaml --output-dir out\n");
  vc3d::rendering::write_gif(nerf / "render" / "render_nerf.gif", {torch::rand({16, 16, 3})});
  write(nerf / "train" / "command.txt", "vc3d-nerf train --config configs/nerf_lego_fast.yaml --data d --output-dir o\n");
  write(nerf / "train" / "train_log.json",
        R"([{"step": 10, "elapsed_s": 3.0, "loss": 0.1, "val_psnr": 12.0}, {"step": 20, "elapsed_s": 6.5, "loss": 0.05},
            {"step": 30, "elapsed_s": 9.0, "loss": 0.04, "val_psnr": 15.0},
            {"summary": {"steps": 30, "elapsed_s": 10.0, "final_val_psnr": 15.5, "threads": 2, "field": "grid"}}])");
  write(nerf / "evaluate" / "command.txt",
        "vc3d-nerf evaluate --config configs/nerf_lego_fast.yaml --data d --output-dir o\n");
  write(nerf / "evaluate" / "metrics.json", R"({"psnr_mean": 33.1, "ssim_mean": 0.97, "n_views": 4, "weights_steps": 12000,
      "field": "grid", "render_rays_per_second": 90000, "threads": 2, "views": []})");
  // A capture: its training and two evaluations of its checkpoints (out of order).
  write(nerf / "fern_train" / "command.txt",
        "vc3d-nerf train --config configs/nerf_capture.yaml --data ../shared/data/llff_fern --output-dir fern_train\n");
  write(nerf / "fern_train" / "train_log.json",
        R"([{"step": 20, "elapsed_s": 30.0, "loss": 0.1}, {"step": 40, "elapsed_s": 61.0, "loss": 0.05},
            {"step": 60, "elapsed_s": 90.0, "loss": 0.04}, {"step": 80, "elapsed_s": 121.0, "loss": 0.03}])");
  for (const auto& [minute, steps, psnr] : {std::tuple{2, 80, 17.4}, std::tuple{1, 40, 16.3}}) {
    const fs::path e = nerf / ("fern_eval_" + std::to_string(minute));
    write(e / "command.txt", "vc3d-nerf evaluate --config configs/nerf_capture.yaml --data ../shared/data/llff_fern "
                             "--output-dir o --checkpoint fern_train/checkpoint_" + std::to_string(minute) + "min.pt\n");
    write(e / "metrics.json", "{\"psnr_mean\": " + std::to_string(psnr) + ", \"ssim_mean\": 0.4, \"n_views\": 3, "
                              "\"weights_steps\": " + std::to_string(steps) + ", \"image_size\": [504, 378], "
                              "\"weights\": \"out/fern_train/checkpoint_" + std::to_string(minute) + "min.pt\", "
                              "\"appearance\": {\"model\": \"affine\", \"psnr_right_half_fit_left\": 18.25}}");
  }
  write(r / "bench-render" / "command.txt", "vc3d-bench-render --size 64 --no-speed\n");
  write(r / "bench-render" / "result.json", R"({"benchmark": "render", "image_size": [64, 64], "threads": 2, "speed": [],
      "speed_vs_error": [
        {"field": "course_sdf_volume", "samples_per_ray": 64, "seconds": 0.02, "reference_samples": 256, "psnr_color_dB": 30.0},
        {"field": "course_sdf_volume", "samples_per_ray": 16, "seconds": 0.01, "reference_samples": 256, "psnr_color_dB": 20.0},
        {"field": "volsdf_density", "samples_per_ray": 16, "seconds": 0.01, "reference_samples": 256, "psnr_color_dB": 25.0},
        {"field": "volsdf_density", "samples_per_ray": 64, "seconds": 0.03, "reference_samples": 256, "psnr_color_dB": 40.0}]})");
  write(r / "bench-nerf" / "command.txt", "vc3d-bench-nerf --data d --eval-views 1\n");
  write(r / "bench-nerf" / "result.json", R"({"threads": 2, "training": {"fast": {"rays_per_second": 1000}},
      "rendering": {"fast_with_grid": {"rays_per_second": 90000, "samples_per_ray": 20, "psnr": 33.0}},
      "field_kernel": {"by_threads": [{"threads": 2, "fused_over_ops_forward_backward": 1.72,
          "fused": {"forward_backward_samples_per_second": 1745580, "forward_backward_fraction_of_matmul_peak": 0.223},
          "ops": {"forward_backward_samples_per_second": 1012725}}]},
      "psnr_against_time": [{"checkpoint": "checkpoint_2min", "train_seconds": 120, "test_psnr": 28.0},
                            {"checkpoint": "checkpoint_1min", "train_seconds": 60, "test_psnr": 23.0}]})");

  // Problem 2: the cube set, the four-way experiment, the benchmark, an undeclared CSV.
  write(r / "points" / "cubes" / "command.txt", "vc3d-cubes --output-dir out --num-cubes 24\n");
  write(r / "points" / "cubes" / "meta.json", R"({"focal": 1.5, "cameras": [[1, 2, 3]]})");
  const fs::path exp = r / "points" / "experiment";
  write(exp / "command.txt", "vc3d-points experiment --config configs/points.yaml --data d --output-dir o\n");
  write(exp / "config.yaml", "model:\n  image_size: 64\n  decoder: fc\ntrain:\n  epochs: 3\n");
  std::string rows;
  for (const std::string variant : {"clean", "noisy"}) {
    for (const std::string loss : {"chamfer", "hausdorff"}) {
      const fs::path m = exp / (variant + "_" + loss);
      const double frac = loss == "chamfer" ? 1.0 : 0.001;
      write(m / "history.json", "[{\"epoch\": 2, \"evaluated\": true, \"train_loss\": 0.5, \"grad_fraction\": " +
                                    std::to_string(frac) + ", \"eval\": {\"chamfer\": 0.01, \"hausdorff\": 0.2}},"
                                    "{\"epoch\": 1, \"evaluated\": true, \"train_loss\": 1.0, \"grad_fraction\": " +
                                    std::to_string(frac) + ", \"eval\": {\"chamfer\": 0.02, \"hausdorff\": 0.3}}]");
      write(m / "metrics.json", "{\"variant\": \"" + variant + "\", \"loss\": \"" + loss +
                                    "\", \"eval\": {\"chamfer\": 0.01, \"hausdorff\": 0.2, \"fscore\": 0.5}, \"seconds\": 3}");
      write(m / "history.csv", "epoch,evaluated,train_loss,grad_fraction,seconds\n1,1,1.0,1.0,3.0\n2,1,0.5,1.0,3.1\n");
      write_cloud(m / "predictions" / "3_1_pred.ply", 64, 0.0);
      write_cloud(m / "predictions" / "3_1_gt.ply", 64, 0.1);
      rows += std::string(rows.empty() ? "" : ",") + "{\"model\": \"" + variant + "_" + loss + "\", \"variant\": \"" +
              variant + "\", \"loss\": \"" + loss + "\", \"eval\": {\"chamfer\": 0.01}, \"seconds\": 3}";
    }
  }
  rows += R"(, {"model": "mean_shape_fitted", "variant": "clean", "loss": "none", "eval": {"chamfer": 0.2, "hausdorff": 0.5, "fscore": 0.1}})";
  write(exp / "table.json", "{\"rows\": [" + rows + "], \"threads\": 1}");
  write(exp / "analysis.md", "# Why\n\nHD reaches one point per step.\n");
  write(exp / "extra.csv", "a,b,c\n1,2,3\n2,3,4\n");
  write(r / "bench-points" / "command.txt", "vc3d-bench-points --quick\n");
  write(r / "bench-points" / "result.json", R"({"threads": 2, "cases": [
      {"B": 8, "N": 1000, "chamfer": {"vc3d_auto": {"seconds": 0.002, "rel_error_vs_reference": 1e-7},
                                      "torch_cdist": {"seconds": 0.02}},
       "hausdorff": {"vc3d_auto": {"seconds": 0.002}}, "bare_kd_tree_query": {"seconds": 0.001},
       "open3d_forward_only": {"seconds": 0.004}},
      {"B": 1, "N": 100000, "chamfer": {"vc3d_auto": {"seconds": 0.2}, "torch_cdist": {"skipped": "too big"}},
       "hausdorff": {"vc3d_auto": {"seconds": 0.2}}, "bare_kd_tree_query": {"seconds": 0.1},
       "open3d_forward_only": {"seconds": 0.4}}]})");

  // Problem 3: a quick experiment (degrees 0, 1, 2 and CGAL's Poisson), a reconstruct run of
  // PCL's Poisson with a mesh larger than the page's limit, and the benchmark twice: the full
  // run given first, a quick run after it (the full one must stay).
  const fs::path surf = r / "surface" / "experiment";
  write(surf / "command.txt", "vc3d-surface-experiment --quick --reference bun_zipper.ply --output-dir o\n");
  std::string results;
  const std::vector<std::pair<std::string, int>> settings = {{"mls-d0", 0}, {"mls-d1", 1}, {"mls-d2", 2}, {"cgal-poisson", -1}};
  for (const auto& [name, degree] : settings) {
    vc3d::geometry::write_ply_mesh(surf / "runs" / name / "mesh.ply", uv_sphere(8));
    const std::string method = degree < 0 ? "cgal-poisson" : "mls";
    results += std::string(results.empty() ? "" : ",") + "{\"setting\": \"" + name + "\", \"method\": \"" + method +
               "\"" + (degree >= 0 ? ", \"degree\": " + std::to_string(degree) + ", \"resolution\": 96, \"voxel_size\": 0.002, "
                                     "\"voxel_count\": {\"x\": 90, \"y\": 88, \"z\": 70, \"total\": 554400}"
                                   : std::string()) +
               ", \"total_time_s\": " + std::to_string(degree < 0 ? 1.5 : 1.0 + degree) + ", \"triangles\": 112, \"quality\": {\"chamfer\": " +
               std::to_string(0.001 * (3 - degree)) + ", \"hausdorff\": 0.01, \"fscore\": 0.9}}";
  }
  write(surf / "results.json", "[" + results + "]");
  write(surf / "answers.md", "# Answers\n\nf1 is closer than f0.\n");
  vc3d::geometry::PointCloud constraints;
  constraints.points = vc3d::geometry::Points::Random(300, 3);
  constraints.colours = (vc3d::geometry::Points::Random(300, 3).array() + 1.0) / 2.0;
  vc3d::geometry::write_ply_points(surf / "runs" / "mls-d1" / "constraints.ply", constraints);
  const fs::path pcl = r / "surface" / "pcl-poisson";
  write(pcl / "command.txt", "vc3d-reconstruct --method pcl-poisson --reference bun_zipper.ply --output-dir o\n");
  vc3d::geometry::write_ply_mesh(pcl / "mesh.ply", uv_sphere(120));  // 28560 triangles
  write(pcl / "metrics.json", R"({"method": "pcl-poisson", "triangles": 28560, "total_time_s": 30.0,
                                  "quality": {"chamfer": 0.004, "hausdorff": 0.05, "fscore": 0.7}})");
  write(r / "surface" / "failed" / "command.txt", "vc3d-reconstruct --method pcl-greedy --output-dir o\n");
  write(r / "surface" / "failed" / "metrics.json", R"({"method": "pcl-greedy", "error": "no triangles"})");
  write(r / "bench-surface-full" / "command.txt", "vc3d-bench-surface --samples 50000\n");
  write(r / "bench-surface-full" / "result.json", R"({"benchmark": "surface", "threads": 2, "runs": [
      {"name": "mls-d1-res64", "method": "mls", "degree": 1, "time_s": 0.5, "chamfer": 0.003},
      {"name": "mls-d1-res256", "method": "mls", "degree": 1, "time_s": 8.0, "chamfer": 0.0004},
      {"name": "pcl-greedy", "method": "pcl-greedy", "time_s": 0.05, "chamfer": 0.0002}]})");
  write(r / "report" / "command.txt", "vc3d-report --runs runs --output-dir report\n");  // not a result
  // The scan-scale benchmark's result as its --output writes it: a clean and a noisy input.
  write(r / "bench-scan-scale" / "command.txt", "scan_scale_bench.py --bin build/bin --mesh m.ply --work w\n");
  write(r / "bench-scan-scale" / "result.json", R"json({"benchmark": "scan_scale_surface", "threads": 2,
      "distance": "exact point-to-triangle (vc3d-mesh-quality)", "rows": [
      {"method": "vc3d-mls-d1-sphere", "points": 1000000, "noisy": false, "resolution": 512, "wall_s": 9.8,
       "peak_rss_mb": 581.0, "chamfer_rel_diagonal": 1.12e-5, "hausdorff_rel_diagonal": 3.7e-4, "fscore": 1.0,
       "triangles": 1500000},
      {"method": "open3d-poisson-d10", "points": 1000000, "noisy": true, "noise": 0.0025, "outliers": 0.02,
       "wall_s": 120.0, "peak_rss_mb": 2700.0, "chamfer_rel_diagonal": 8.2e-4, "hausdorff_rel_diagonal": 5.8e-2,
       "fscore": 0.9999, "triangles": 8000000}]})json");
  write(r / "bench-surface-quick" / "command.txt", "vc3d-bench-surface --quick\n");
  write(r / "bench-surface-quick" / "result.json", R"({"benchmark": "surface", "threads": 2, "runs": [
      {"name": "quick-only-run", "method": "mls", "degree": 1, "time_s": 0.5, "chamfer": 0.003}]})");
  return fx;
}

ReportOptions options_for(const Fixture& fx, const fs::path& out) {
  ReportOptions options;
  options.runs = {fx.runs};
  options.output_dir = out;
  options.web_dir = VC3D_REPORT_WEB_DIR;
  options.reference_dir = fx.reference;
  options.max_faces = 5000;
  return options;
}

const TableSpec* table_with_id(const ReportSummary& s, const std::string& id) {
  for (const auto& [section, t] : s.tables) {
    if (t.id == id) return &t;
  }
  return nullptr;
}

std::vector<std::string> first_column(const TableSpec& t) {
  std::vector<std::string> out;
  for (const auto& row : t.rows) out.push_back(row.at(0));
  return out;
}

// The report of the fixture, built once: the browser test (report.browser) opens this page.
struct Built {
  Fixture fx;
  ReportSummary summary;
  std::string html, md;
};

const Built& built() {
  static const Built b = [] {
    Built x;
    x.fx = make_fixture(fs::path(VC3D_REPORT_FIXTURE_DIR) / "input");
    const fs::path out = fs::path(VC3D_REPORT_FIXTURE_DIR) / "report";
    fs::remove_all(out);
    x.summary = build_report(options_for(x.fx, out));
    x.html = read_all(x.summary.html);
    x.md = read_all(x.summary.markdown);
    return x;
  }();
  return b;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(report)

BOOST_AUTO_TEST_CASE(discovers_runs_and_their_sections) {
  const Fixture fx = make_fixture(fs::temp_directory_path() / "vc3d_report_discover");
  const auto runs = discover_runs({fx.runs});
  std::map<std::string, const Run*> by_name;
  for (const auto& r : runs) by_name[r.dir.filename().string()] = &r;
  BOOST_TEST(by_name.at("box")->section == Section::kProblem1);
  BOOST_TEST(by_name.at("box")->images.size() == 5u);
  BOOST_TEST(by_name.at("bench-nerf")->section == Section::kProblem1);
  BOOST_TEST(by_name.at("experiment")->section == Section::kProblem3);  // the surface one sorts last
  BOOST_TEST(by_name.at("bench-points")->section == Section::kProblem2);
  BOOST_TEST(by_name.at("pcl-poisson")->plys.size() == 1u);
  BOOST_TEST(section_of_tool("vc3d-nerf") == Section::kProblem1);
  BOOST_TEST(section_of_tool("vc3d-cubes") == Section::kProblem2);
  BOOST_TEST(section_of_tool("vc3d-bench-surface") == Section::kProblem3);
  BOOST_TEST(by_name.at("bench-scan-scale")->section == Section::kProblem3);
  BOOST_TEST(section_of_tool("make") == Section::kOther);
  fs::remove_all(fx.root);
}

BOOST_AUTO_TEST_CASE(each_problem_has_its_comparison_table) {
  const Built& b = built();
  const TableSpec* p1 = table_with_id(b.summary, "p1-table");
  BOOST_TEST_REQUIRE(p1);
  BOOST_TEST(p1->columns == (std::vector<std::string>{"picture", "run", "size", "frames compared", "PSNR (dB)"}));
  // grid_vis and ray_vis (reference pooled to 32x32) and the GIF (2 of its frames against 4).
  const auto pictures = first_column(*p1);
  BOOST_TEST((std::set<std::string>(pictures.begin(), pictures.end()) ==
              std::set<std::string>{"grid_vis.png", "ray_vis.png", "render_cube.gif"}));
  for (const auto& row : p1->rows) {
    if (row[0] == "grid_vis.png") BOOST_TEST(std::stod(row[4]) > 20.0);  // 0.05 noise: about 26 dB
    if (row[0] == "render_cube.gif") BOOST_TEST(row[3] == "2");
  }
  const TableSpec* nerf = table_with_id(b.summary, "p1-nerf-table");
  BOOST_TEST_REQUIRE(nerf);
  BOOST_TEST_REQUIRE(nerf->rows.size() == 1u);
  BOOST_TEST(nerf->rows[0][0] == "nerf_lego_fast");
  BOOST_TEST(nerf->rows[0][3] == "10");     // training time from train_log.json
  BOOST_TEST(nerf->rows[0][6] == "33.10");  // test PSNR from the evaluation
  // The capture's checkpoints, by training time: the minutes from the training log at the
  // checkpoint's step, the appearance protocol's figure beside the headline one.
  const TableSpec* captures = table_with_id(b.summary, "p1-nerf-captures-table");
  BOOST_TEST_REQUIRE(captures);
  BOOST_TEST_REQUIRE(captures->rows.size() == 2u);
  BOOST_TEST(captures->rows[0][0] == "llff_fern");
  BOOST_TEST(captures->rows[0][1] == "504x378");
  BOOST_TEST(captures->rows[0][2] == "fern_train/checkpoint_1min.pt");
  BOOST_TEST(captures->rows[0][4] == "1.0");   // 61 s at step 40
  BOOST_TEST(captures->rows[1][4] == "2.0");   // 121 s at step 80
  BOOST_TEST(captures->rows[1][5] == "17.40");
  BOOST_TEST(captures->rows[1][7] == "18.25");
  BOOST_TEST(captures->rows[1][8] == "affine");

  const TableSpec* p2 = table_with_id(b.summary, "p2-table");
  BOOST_TEST_REQUIRE(p2);
  BOOST_TEST(p2->columns.size() == 8u);
  BOOST_TEST(p2->columns[6] == "points with a gradient (mean over epochs)");
  BOOST_TEST(first_column(*p2) == (std::vector<std::string>{"clean_chamfer", "clean_hausdorff", "noisy_chamfer",
                                                             "noisy_hausdorff", "mean_shape_fitted"}));
  BOOST_TEST(p2->rows[0][6] == "100.000%");
  BOOST_TEST(p2->rows[1][6] == "0.100%");

  const TableSpec* p3 = table_with_id(b.summary, "p3-table");
  BOOST_TEST_REQUIRE(p3);
  BOOST_TEST(p3->columns == (std::vector<std::string>{"setting", "method", "degree", "time (s)", "Chamfer", "Hausdorff",
                                                       "F-score", "triangles"}));
  // The failed pcl-greedy run is left out; the reconstruct run joins the experiment's rows.
  BOOST_TEST(first_column(*p3) == (std::vector<std::string>{"mls-d0", "mls-d1", "mls-d2", "cgal-poisson", "pcl-poisson"}));
  BOOST_TEST(p3->row_keys == first_column(*p3));

  const TableSpec* scan = table_with_id(b.summary, "p3-scan-scale-table");
  BOOST_TEST_REQUIRE(scan);
  BOOST_TEST(first_column(*scan) == (std::vector<std::string>{"1000000 clean", "1000000, noise 0.25%, outliers 2%"}));
  BOOST_TEST(scan->rows[0][1] == "vc3d-mls-d1-sphere");
  BOOST_TEST(scan->rows[1][2] == "-");  // Poisson has a depth, not a resolution
  BOOST_TEST(scan->label.find("point-to-triangle") != std::string::npos);
  BOOST_TEST(scan->rows[1][6] == "5.800");  // Hausdorff in per cent of the diagonal

  // The box fit against the course's result.
  bool fit = false;
  for (const auto& [section, t] : b.summary.tables) {
    if (t.title.find("Box fit") == std::string::npos) continue;
    fit = true;
    BOOST_TEST(t.rows.at(0).at(3) == "0.0020");  // largest |difference| of the centre
  }
  BOOST_TEST(fit);
}

BOOST_AUTO_TEST_CASE(charts_are_declared_with_units_and_sorted_x) {
  const Built& b = built();
  std::set<std::string> capabilities;
  for (const auto& [section, c] : b.summary.charts) {
    BOOST_TEST_CONTEXT(c.title) {
      BOOST_TEST(!c.x.unit.empty());
      BOOST_TEST(!c.y.unit.empty());
      BOOST_TEST(!c.x.label.empty());
      BOOST_TEST(!c.series.empty());
      for (const auto& s : c.series) {
        BOOST_TEST(s.x.size() == s.y.size());
        BOOST_TEST(std::is_sorted(s.x.begin(), s.x.end()));
      }
      // No chart is made from a CSV: every chart names the JSON data its section declared.
      BOOST_TEST(c.source.find(".csv") == std::string::npos);
      BOOST_TEST(c.title.find("extra") == std::string::npos);
    }
    if (!c.capability.empty()) capabilities.insert(c.capability);
  }
  BOOST_TEST((capabilities == std::set<std::string>{"rendering", "nerf", "points", "surface"}));
  std::map<std::string, const ChartSpec*> by_capability;
  for (const auto& [section, c] : b.summary.charts) by_capability.emplace(c.capability, &c);
  BOOST_TEST(by_capability.at("points")->x.log);  // 8000 to 100000 points
  BOOST_TEST(by_capability.at("points")->y.unit == "s");
  BOOST_TEST(by_capability.at("surface")->x.log);  // 0.05 s to 30 s
  BOOST_TEST(by_capability.at("rendering")->y.unit == "dB");
  BOOST_TEST(by_capability.at("nerf")->x.unit == "s");
  // The full benchmark stays; the quick one given after it does not replace it.
  BOOST_TEST(b.html.find("quick-only-run") == std::string::npos);
  BOOST_TEST(b.html.find("mls-d1-res256") != std::string::npos);
  // Training curves: one per quantity, x in epochs.
  int curves = 0;
  for (const auto& [section, c] : b.summary.charts) {
    if (section == Section::kProblem2 && c.capability.empty()) {
      ++curves;
      BOOST_TEST(c.x.label == "epoch");
    }
  }
  BOOST_TEST(curves == 5);
}

BOOST_AUTO_TEST_CASE(every_p3_mesh_gets_a_view_and_large_meshes_are_decimated) {
  const Built& b = built();
  const TableSpec* p3 = table_with_id(b.summary, "p3-table");
  BOOST_TEST_REQUIRE(p3);
  for (const auto& key : p3->row_keys) {
    BOOST_TEST(std::count(b.summary.view_keys.begin(), b.summary.view_keys.end(), key) == 1);
  }
  BOOST_TEST(b.html.find("28560 triangles, shown decimated to") != std::string::npos);
  BOOST_TEST(b.html.find("data-group=\"p3\"") != std::string::npos);
  // Predicted against ground truth for each of the four models, and the constraints.
  BOOST_TEST(std::count(b.summary.view_keys.begin(), b.summary.view_keys.end(), "clean_chamfer:3_1") == 1);
  BOOST_TEST(b.summary.views == 5 + 4 + 1);
}

BOOST_AUTO_TEST_CASE(page_is_self_contained_and_ordered_like_the_course) {
  const Built& b = built();
  const std::string& html = b.html;
  BOOST_TEST(html.find("src=\"http") == std::string::npos);  // offline: nothing fetched
  BOOST_TEST(html.find("id=\"other\"") == std::string::npos);  // an earlier report is no run to show
  BOOST_TEST(html.find("OrbitControls") != std::string::npos);
  // Headings in the course's order, each answer under its problem.
  std::vector<std::size_t> at;
  for (const char* id : {"id=\"p1-1\"", "id=\"p1-2\"", "id=\"p1-3\"", "id=\"p1-4\"", "id=\"p1-nerf\"", "id=\"p2-1a\"",
                         "id=\"p2-1b\"", "id=\"p2-2a\"", "id=\"p2-2b\"", "id=\"p2-2d\"", "id=\"p3-1\"", "id=\"p3-2\"",
                         "id=\"p3-3\""}) {
    at.push_back(html.find(id));
    BOOST_TEST_CONTEXT(id) { BOOST_TEST(at.back() != std::string::npos); }
  }
  BOOST_TEST(std::is_sorted(at.begin(), at.end()));
  const auto t = html.find("exp(-31)");
  BOOST_TEST((t > html.find("id=\"p1-3\"") && t < html.find("id=\"p1-4\"")));
  const auto hd = html.find("HD reaches one point per step.");
  BOOST_TEST((hd > html.find("id=\"p2-2d\"") && hd < html.find("id=\"p3-1\"")));
  // Raw metadata collapsed, not in the flow; the machine facts label every table.
  BOOST_TEST(html.find("<details><summary>Raw data of points/cubes</summary>") != std::string::npos);
  BOOST_TEST(html.find("2 cores, 2 threads (test CPU) (quick form)") != std::string::npos);
  BOOST_TEST(html.find("PSNR against it") != std::string::npos);  // the course's picture beside ours

  // The Markdown twin carries the same tables and links the pictures.
  const std::string& md = b.md;
  BOOST_TEST(md.find("| mls-d1 | mls | 1 |") != std::string::npos);
  BOOST_TEST(md.find("| clean_hausdorff | clean | hausdorff |") != std::string::npos);
  // The NeRF field kernel's table: one row a thread count, the ratio and the share of the peak.
  const auto kernel = md.find("fused kernel against the op graph");
  BOOST_TEST(kernel != std::string::npos);
  BOOST_TEST(md.find("| 1.72 | 0.223 |", kernel) != std::string::npos);
  BOOST_TEST(md.find("](assets/render_box/grid_vis.png)") != std::string::npos);
  BOOST_TEST(md.find("](assets/reference/grid_vis.png)") != std::string::npos);
  BOOST_TEST(fs::exists(b.summary.html.parent_path() / "assets" / "render_box" / "grid_vis.png"));
}

BOOST_AUTO_TEST_CASE(missing_runs_name_the_command_that_makes_them) {
  const Fixture fx = make_fixture(fs::temp_directory_path() / "vc3d_report_missing");
  ReportOptions options = options_for(fx, fs::temp_directory_path() / "vc3d_report_missing_out");
  options.runs = {fx.runs / "render"};
  const ReportSummary s = build_report(options);
  const std::string md = read_all(s.markdown);
  // exp(-31) = 3.442e-14 (printed with three significant digits) from the library.
  std::ostringstream expected;
  expected.precision(3);
  expected << std::scientific << std::exp(-31.0);
  BOOST_TEST(md.find(expected.str()) != std::string::npos);
  bool points = false, surface = false, nerf = false;
  for (const auto& m : s.missing) {
    points = points || m.find("vc3d-points experiment") != std::string::npos;
    surface = surface || m.find("vc3d-surface-experiment") != std::string::npos;
    nerf = nerf || m.find("vc3d-nerf") != std::string::npos;
  }
  BOOST_TEST(points);
  BOOST_TEST(surface);
  BOOST_TEST(nerf);
  fs::remove_all(fx.root);
  fs::remove_all(options.output_dir);
}

BOOST_AUTO_TEST_CASE(bad_options_are_clear_errors) {
  ReportOptions options;
  BOOST_CHECK_THROW(build_report(options), std::invalid_argument);  // no runs
  options.runs = {"/nonexistent/vc3d_run"};
  options.output_dir = fs::temp_directory_path() / "vc3d_report_bad";
  options.web_dir = VC3D_REPORT_WEB_DIR;
  BOOST_CHECK_THROW(build_report(options), std::invalid_argument);  // missing run folder
  options.runs = {fs::temp_directory_path()};
  options.web_dir = "/nonexistent/web";
  try {
    build_report(options);
    BOOST_FAIL("expected std::invalid_argument for missing web assets");
  } catch (const std::invalid_argument& e) {
    BOOST_TEST(std::string(e.what()).find("three.min.js") != std::string::npos);
  }
}

BOOST_AUTO_TEST_SUITE_END()
