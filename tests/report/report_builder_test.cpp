#include "report_builder.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <boost/test/unit_test.hpp>
#include <torch/types.h>

#include "vc3d/common/atomic_file.h"
#include "vc3d/geometry/ply_io.h"
#include "vc3d/rendering/image_io.h"

namespace fs = std::filesystem;
using namespace vc3d::report;

BOOST_TEST_DONT_PRINT_LOG_VALUE(vc3d::report::Section)

namespace {

std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t p = 0; (p = text.find(what, p)) != std::string::npos; p += what.size()) ++n;
  return n;
}

// Fixture runs shaped like the tools' outputs: a render run (pictures), a surface run (a mesh, a
// cloud, metrics and an experiment table with times) and a points run with a loss curve.
fs::path make_fixture(const fs::path& root) {
  fs::remove_all(root);
  torch::manual_seed(3);
  const fs::path render = root / "render";
  vc3d::write_text_atomically(render / "command.txt", "vc3d-render --config configs/box.yaml --output-dir out\n");
  vc3d::write_text_atomically(render / "config.yaml", "seed: 1\n");
  vc3d::rendering::write_png(render / "grid_vis.png", torch::rand({32, 32, 3}));
  vc3d::rendering::write_gif(render / "render_cube.gif", {torch::rand({16, 16, 3}), torch::rand({16, 16, 3})});

  const fs::path surface = root / "surface";
  vc3d::write_text_atomically(surface / "command.txt", "vc3d-reconstruct --input bunny.ply --output-dir out\n");
  vc3d::geometry::TriangleMesh mesh;
  mesh.vertices.resize(4, 3);
  mesh.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  mesh.faces.resize(4, 3);
  mesh.faces << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  vc3d::geometry::write_ply_mesh(surface / "mesh.ply", mesh);
  vc3d::geometry::PointCloud cloud;
  cloud.points = vc3d::geometry::Points::Random(500, 3);
  cloud.colours = (vc3d::geometry::Points::Random(500, 3).array() + 1.0) / 2.0;
  vc3d::geometry::write_ply_points(surface / "constraints.ply", cloud);
  vc3d::write_text_atomically(surface / "metrics.json",
                              R"({"voxel_size": 0.0015, "triangles": 4, "quality": {"chamfer": 1.5e-4}})");
  vc3d::write_text_atomically(surface / "experiment.json",
                              R"({"rows": [{"method": "mls-d1", "time_s": 2.0, "chamfer": 1e-4},
                                           {"method": "cgal-poisson", "time_s": 1.3, "chamfer": 2e-4}]})");
  vc3d::write_text_atomically(surface / "answers.md", "| degree | chamfer |\n| --- | --- |\n| 1 | 1e-4 |\n");

  const fs::path points = root / "points";
  vc3d::write_text_atomically(points / "command.txt", "vc3d-points train --loss chamfer --output-dir out\n");
  vc3d::write_text_atomically(points / "losses.csv", "epoch,train_loss,eval_loss\n0,1.0,1.2\n1,0.5,0.6\n2,0.2,0.3\n");
  vc3d::write_text_atomically(points / "analysis.md", "# Analysis\n\nHD reaches one point per step.\n");
  return root;
}

ReportOptions options_for(const fs::path& runs, const fs::path& out) {
  ReportOptions options;
  options.runs = {runs};
  options.output_dir = out;
  options.web_dir = VC3D_REPORT_WEB_DIR;
  return options;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(report)

BOOST_AUTO_TEST_CASE(discovers_runs_and_their_sections) {
  const fs::path root = make_fixture(fs::temp_directory_path() / "vc3d_report_discover");
  const auto runs = discover_runs({root});
  BOOST_TEST_REQUIRE(runs.size() == 3u);
  std::map<std::string, const Run*> by_name;
  for (const auto& r : runs) by_name[r.dir.filename().string()] = &r;
  BOOST_TEST(by_name.at("render")->section == Section::kVolumeRendering);
  BOOST_TEST(by_name.at("render")->images.size() == 2u);
  BOOST_TEST(by_name.at("surface")->section == Section::kSurface);
  BOOST_TEST(by_name.at("surface")->plys.size() == 2u);
  BOOST_TEST(by_name.at("surface")->jsons.size() == 2u);
  BOOST_TEST(by_name.at("points")->section == Section::kPoints);
  BOOST_TEST(by_name.at("points")->csvs.size() == 1u);
  BOOST_TEST(section_of_tool("vc3d-nerf") == Section::kNerf);
  BOOST_TEST(section_of_tool("vc3d-bench-surface") == Section::kBenchmarks);
  fs::remove_all(root);
}

BOOST_AUTO_TEST_CASE(builds_a_self_contained_page_and_markdown) {
  // Written to a fixed build-tree folder: the browser test (report.browser) opens this page.
  const fs::path root = make_fixture(fs::path(VC3D_REPORT_FIXTURE_DIR) / "runs");
  const fs::path out = fs::path(VC3D_REPORT_FIXTURE_DIR) / "report";
  fs::remove_all(out);
  const ReportSummary summary = build_report(options_for(root, out));
  BOOST_TEST(summary.runs == 3);
  BOOST_TEST(summary.images == 2);
  BOOST_TEST(summary.views == 2);    // mesh.ply and constraints.ply
  BOOST_TEST(summary.charts >= 2);   // the loss curve and the speed-against-error scatter
  BOOST_TEST(summary.missing.size() == 1u);  // no NeRF run given
  BOOST_TEST(summary.missing.front().find("vc3d-nerf") != std::string::npos);

  const std::string html = read_all(summary.html);
  BOOST_TEST(count(html, "data:image/png;base64,") == 1u);
  BOOST_TEST(count(html, "data:image/gif;base64,") == 1u);
  BOOST_TEST(count(html, "class=\"vc3d-view\"") == 2u);
  BOOST_TEST(html.find("src=\"http") == std::string::npos);  // offline: nothing fetched
  BOOST_TEST(html.find("OrbitControls") != std::string::npos);
  BOOST_TEST(html.find("vc3d-render --config configs/box.yaml") != std::string::npos);
  BOOST_TEST(html.find("exp(-31)") != std::string::npos);
  BOOST_TEST(html.find("HD reaches one point per step.") != std::string::npos);  // analysis cited
  BOOST_TEST(html.find("<table>") != std::string::npos);

  const std::string md = read_all(summary.markdown);
  BOOST_TEST(md.find("## Problem 3: surface reconstruction") != std::string::npos);
  BOOST_TEST(md.find("(assets/render/grid_vis.png)") != std::string::npos);
  BOOST_TEST(fs::exists(out / "assets" / "render" / "grid_vis.png"));
}

BOOST_AUTO_TEST_CASE(theory_numbers_come_from_the_library) {
  const fs::path root = make_fixture(fs::temp_directory_path() / "vc3d_report_theory");
  const fs::path out = fs::temp_directory_path() / "vc3d_report_theory_out";
  build_report(options_for(root / "render", out));
  const std::string md = read_all(out / "report.md");
  // exp(-31) = 3.442e-14 (printed with three significant digits).
  std::ostringstream expected;
  expected.precision(3);
  expected << std::scientific << std::exp(-31.0);
  BOOST_TEST(md.find(expected.str()) != std::string::npos);
  BOOST_TEST(md.find("No measured run was given") != std::string::npos);  // no points/surface run
  fs::remove_all(root);
  fs::remove_all(out);
}

BOOST_AUTO_TEST_CASE(short_point_trainings_are_cited_without_an_experiment) {
  // Two `vc3d-points train` folders as the demo writes them, and no analysis.md.
  const fs::path root = fs::temp_directory_path() / "vc3d_report_short_points";
  fs::remove_all(root);
  for (const std::string loss : {"chamfer", "hausdorff"}) {
    const fs::path run = root / ("clean_" + loss);
    vc3d::write_text_atomically(run / "command.txt", "vc3d-points train --loss " + loss + "\n");
    const double cd = loss == "chamfer" ? 0.004 : 0.02, frac = loss == "chamfer" ? 1.0 : 0.0009765625;
    vc3d::write_text_atomically(run / "metrics.json",
                                R"({"loss": ")" + loss + R"(", "variant": "clean", "eval": {"chamfer": )" +
                                    std::to_string(cd) + R"(, "hausdorff": 0.2, "fscore": 0.5}})");
    vc3d::write_text_atomically(run / "history.json",
                                R"([{"epoch": 1, "grad_fraction": 0.5}, {"epoch": 2, "grad_fraction": )" +
                                    std::to_string(frac) + "}]");
  }
  const fs::path out = fs::temp_directory_path() / "vc3d_report_short_points_out";
  build_report(options_for(root, out));
  const std::string md = read_all(out / "report.md");
  BOOST_TEST(md.find("Measured in the short trainings given") != std::string::npos);
  BOOST_TEST(md.find("| clean, hausdorff | 2.000e-02 | 0.2000 | 0.500 | 0.098% |") != std::string::npos);
  BOOST_TEST(md.find("| clean, chamfer | 4.000e-03 | 0.2000 | 0.500 | 100.000% |") != std::string::npos);
  BOOST_TEST(md.find("No measured run was given") != std::string::npos);  // still names the experiment
  fs::remove_all(root);
  fs::remove_all(out);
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
