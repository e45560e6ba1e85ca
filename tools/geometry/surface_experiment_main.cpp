// vc3d-surface-experiment: the course's Problem 3 questions answered by measurement: MLS degrees
// 0/1/2, a sweep of support and resolution, and every reference method, against a scanned mesh.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "surface_render.h"
#include "surface_run.h"
#include "tool_main.h"
#include "vc3d/common/atomic_file.h"
#include "vc3d/common/interrupt.h"
#include "vc3d/geometry/ply_io.h"

namespace {

namespace g = vc3d::geometry;
namespace s = vc3d::tools::surface;

struct Setting {
  std::string name;
  g::ReconstructOptions options;
  int group = 0;  // 0 MLS degrees, 1 MLS sweep, 2 references
};

struct Row {
  Setting setting;
  s::RunOutputs out;
};

std::string fmt(double v, const char* f = "%.4g") {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// The settings of the experiment: MLS degrees 0/1/2, the sweep (not with --quick), references.
std::vector<Setting> make_settings(const g::ReconstructOptions& defaults, bool quick) {
  std::vector<Setting> settings;
  // The course's degrees 0, 1, 2 are polynomial bases; the library's default degree 1 adds the
  // algebraic sphere's |x|^2 term (MlsBasis::sphere), shown beside them.
  g::ReconstructOptions base = defaults;
  base.mls.basis = g::MlsBasis::polynomial;
  for (int d = 0; d <= 2; ++d) {
    Setting st{"mls-d" + std::to_string(d), base, 0};
    st.options.mls.degree = d;
    settings.push_back(st);
  }
  {
    Setting st{"mls-d1-sphere", base, 0};
    st.options.mls.degree = 1;
    st.options.mls.basis = g::MlsBasis::sphere;
    settings.push_back(st);
  }
  if (!quick) {
    auto sweep = [&](const std::string& name, auto edit) {
      Setting st{name, base, 1};
      st.options.mls.degree = 1;
      edit(st.options);
      settings.push_back(st);
    };
    sweep("mls-d1-r3s", [](g::ReconstructOptions& o) { o.mls.radius_spacing_factor = 3; });
    sweep("mls-d1-r8s", [](g::ReconstructOptions& o) { o.mls.radius_spacing_factor = 8; });
    sweep("mls-d2-r8s", [](g::ReconstructOptions& o) { o.mls.degree = 2; o.mls.radius_spacing_factor = 8; });
    sweep("mls-d2-r8s-ridge1e-6", [](g::ReconstructOptions& o) {
      o.mls.degree = 2;
      o.mls.radius_spacing_factor = 8;
      o.mls.regularisation = 1e-6;
    });
    sweep("mls-d1-knn20", [](g::ReconstructOptions& o) { o.mls.neighbours = g::MlsNeighbours::knn; o.mls.k = 20; });
    sweep("mls-d1-knn60", [](g::ReconstructOptions& o) { o.mls.neighbours = g::MlsNeighbours::knn; o.mls.k = 60; });
    sweep("mls-d1-gauss", [](g::ReconstructOptions& o) { o.mls.weight = g::MlsWeight::gaussian; });
    sweep("mls-d1-res64", [](g::ReconstructOptions& o) { o.resolution = 64; });
    sweep("mls-d1-res256", [](g::ReconstructOptions& o) { o.resolution = 256; });
    sweep("mls-d1-trim3", [](g::ReconstructOptions& o) { o.trim_factor = 3; });
    sweep("mls-d2-trim3", [](g::ReconstructOptions& o) { o.mls.degree = 2; o.trim_factor = 3; });
    sweep("mls-d1-cgal-mesher", [](g::ReconstructOptions& o) { o.mesher = g::Mesher::cgal; });
  }
  std::vector<g::SurfaceMethod> refs = {g::SurfaceMethod::cgal_poisson, g::SurfaceMethod::pcl_greedy};
  if (!quick) {
    refs.push_back(g::SurfaceMethod::pcl_poisson);
    refs.push_back(g::SurfaceMethod::pcl_mls_greedy);
  }
  for (auto m : refs) {
    Setting st{g::to_string(m), base, 2};
    st.options.method = m;
    settings.push_back(st);
  }

  return settings;
}

// What the runs of an experiment depend on besides their setting's name: runs/experiment.json,
// compared by --resume before it reuses a finished run.
nlohmann::json describe_experiment(const std::string& in, const std::string& reference, bool quick,
                                   const vc3d::tools::Config& config) {
  return {{"input", std::filesystem::absolute(in).lexically_normal().string()},
          {"reference", std::filesystem::absolute(reference).lexically_normal().string()},
          {"quick", quick},
          {"config", config.to_yaml()}};
}

// --resume: the settings whose runs/<name>/metrics.json exists (a finished run, or a failure it
// recorded), read back; throws UsageError when runs/ belongs to another input or options.
std::map<std::string, Row> read_finished(const std::vector<Setting>& settings, const std::filesystem::path& runs,
                                         const nlohmann::json& description) {
  std::map<std::string, Row> finished;
  const std::filesystem::path described = runs / "experiment.json";
  if (!std::filesystem::exists(described)) return finished;
  std::ifstream in(described);
  const nlohmann::json before = nlohmann::json::parse(in, nullptr, false);
  if (before != description)
    throw vc3d::tools::UsageError("--resume: " + described.string() +
                                  " was written by an experiment with another input or options; run without "
                                  "--resume and with --overwrite to start again");
  for (const Setting& st : settings) {
    const std::filesystem::path dir = runs / st.name;
    if (!std::filesystem::exists(dir / "metrics.json")) continue;
    std::ifstream m(dir / "metrics.json");
    const nlohmann::json metrics = nlohmann::json::parse(m, nullptr, false);
    if (metrics.is_object() && metrics.contains("error")) {
      finished[st.name] = Row{st, {}};
      finished[st.name].out.metrics = metrics;
    } else {
      finished[st.name] = Row{st, s::read_outputs(dir)};
    }
  }
  return finished;
}

// Runs every setting not in `finished`; a reference library that fails is a result too (PCL's
// Poisson is known to), recorded in its runs/<name>/metrics.json. Each run's folder is complete
// once its metrics.json is written: a signal stops the loop after the run in progress.
std::vector<Row> run_settings(const std::vector<Setting>& settings, std::map<std::string, Row> finished,
                              const g::PointCloud& cloud, const g::TriangleMesh& ref,
                              const g::MeshQualityOptions& quality, const std::filesystem::path& runs,
                              int image_size) {
  std::vector<Row> rows;
  vc3d::InterruptibleScope interruptible;
  for (std::size_t i = 0; i < settings.size(); ++i) {
    const std::string progress = "[" + std::to_string(i + 1) + "/" + std::to_string(settings.size()) + "] ";
    if (auto it = finished.find(settings[i].name); it != finished.end()) {
      std::cerr << "vc3d-surface-experiment: " << progress << settings[i].name << " (finished before, read back)\n";
      rows.push_back(std::move(it->second));
      continue;
    }
    std::cerr << "vc3d-surface-experiment: " << progress << settings[i].name << "\n";
    const std::filesystem::path dir = runs / settings[i].name;
    try {
      rows.push_back({settings[i], s::run_and_write(cloud, settings[i].options, &ref, quality, dir, image_size)});
    } catch (const vc3d::Interrupted&) {
      throw;
    } catch (const std::runtime_error& e) {
      std::cerr << "vc3d-surface-experiment: " << settings[i].name << " failed: " << e.what() << "\n";
      Row failed{settings[i], {}};
      failed.out.metrics = {{"method", settings[i].name}, {"error", e.what()}};
      std::filesystem::create_directories(dir);
      s::write_json(dir / "metrics.json", failed.out.metrics);
      rows.push_back(failed);
    }
    if (vc3d::interrupt_requested() && i + 1 < settings.size())
      throw vc3d::tools::interrupted_with_checkpoint(
          "run " + std::to_string(i + 1) + " of " + std::to_string(settings.size()), runs);
  }
  return rows;
}

enum class TableFormat { markdown, csv };

// The table's columns of one successful row, formatted for `format` (both tables share them).
std::vector<std::string> row_columns(const Row& r, TableFormat format) {
  const auto& o = r.setting.options;
  const bool mls = o.method == g::SurfaceMethod::mls;
  const bool md = format == TableFormat::markdown;
  const auto& q = *r.out.quality;
  const auto& rec = r.out.reconstruction;
  auto number = [&](double v, const char* markdown_format) { return fmt(v, md ? markdown_format : "%g"); };
  return {r.setting.name,
          g::to_string(o.method) + (md && mls ? "/" + g::to_string(o.mesher) : ""),
          mls ? std::to_string(o.mls.degree) : "-",
          mls ? std::to_string(o.resolution) : "-",
          mls ? fmt(rec.grid.voxel_size) : "-",
          mls && rec.mls_stats.radius > 0 ? fmt(rec.mls_stats.radius) : "-",
          std::to_string(rec.mesh.faces.rows()),
          number(rec.total_seconds, "%.2f"),
          number(q.chamfer, "%.4g"),
          number(q.chamfer_rel, "%.4g"),
          number(q.hausdorff, "%.4g"),
          number(q.fscore, "%.4f"),
          number(q.normal_consistency, "%.4f"),
          number(q.signed_offset, "%.3g")};
}

std::string join(const std::vector<std::string>& columns, const std::string& separator) {
  std::string line;
  for (std::size_t i = 0; i < columns.size(); ++i) line += (i ? separator : "") + columns[i];
  return line;
}

// table.md, table.csv and results.json.
void write_tables(const std::filesystem::path& out, const std::vector<Row>& rows) {
  std::ostringstream md, csv;
  md << "| setting | method | degree | resolution | voxel size | support h | triangles | time (s) | "
        "Chamfer | Chamfer / diag | Hausdorff | F-score@1% | normal consistency | signed offset |\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  csv << "setting,method,degree,resolution,voxel_size,support_radius,triangles,time_s,chamfer,"
         "chamfer_rel,hausdorff,fscore,normal_consistency,signed_offset\n";
  nlohmann::json results = nlohmann::json::array();
  for (const Row& r : rows) {
    nlohmann::json j = r.out.metrics;
    j["setting"] = r.setting.name;
    results.push_back(j);
    if (!r.out.quality) {
      md << "| " << r.setting.name << " | " << g::to_string(r.setting.options.method) << " | failed: "
         << r.out.metrics.value("error", "") << " |||||||||||\n";
      continue;
    }
    md << "| " << join(row_columns(r, TableFormat::markdown), " | ") << " |\n";
    csv << join(row_columns(r, TableFormat::csv), ",") << "\n";
  }
  vc3d::write_text_atomically(out / "table.md", md.str());
  vc3d::write_text_atomically(out / "table.csv", csv.str());
  s::write_json(out / "results.json", results);
}

const Row* find_row(const std::vector<Row>& rows, const std::string& name) {
  for (const Row& r : rows)
    if (r.setting.name == name && r.out.quality) return &r;
  return nullptr;
}

// side_by_side.png (degrees 0, 1, 2 and the first reference, constraints underneath) and
// speed_vs_error.png.
void write_pictures(const std::filesystem::path& out, const g::PointCloud& cloud, const std::vector<Row>& rows,
                    int image_size) {
  const s::View view = s::frame(cloud.points, image_size);
  std::vector<cv::Mat> tiles;
  for (const std::string name : {"mls-d0", "mls-d1", "mls-d2", "cgal-poisson"}) {
    cv::Mat tile;
    if (const Row* r = find_row(rows, name)) {
      tile = s::render_mesh(r->out.reconstruction.mesh, view);
      s::label(tile, name + "  Chamfer " + fmt(r->out.quality->chamfer, "%.3g"));
    } else {
      tile = cv::Mat(image_size, image_size, CV_8UC3, cv::Scalar(255, 255, 255));
      s::label(tile, name + " failed");
    }
    tiles.push_back(tile);
  }
  cv::Mat top, side;
  cv::hconcat(tiles, top);
  if (const Row* r = find_row(rows, "mls-d1")) {
    std::vector<cv::Mat> bottom;
    for (double az : {20.0, 110.0, 200.0, 290.0}) {
      s::View v = view;
      v.azimuth_deg = az;
      cv::Mat t = s::render_values(r->out.reconstruction.constraints.points, r->out.reconstruction.constraints.values, v);
      s::label(t, "constraints, azimuth " + fmt(az, "%.0f"));
      bottom.push_back(t);
    }
    cv::Mat row2;
    cv::hconcat(bottom, row2);
    cv::vconcat(top, row2, side);
  } else {
    side = top;
  }
  s::write_png(out / "side_by_side.png", side);

  // Speed against error.
  std::vector<s::PlotPoint> pts;
  for (const Row& r : rows)
    if (r.out.quality)
      pts.push_back({r.out.reconstruction.total_seconds, r.out.quality->chamfer_rel * 1e3, r.setting.name, r.setting.group});
  s::write_png(out / "speed_vs_error.png",
               s::scatter_plot(pts, "end-to-end time (s, log scale)", "Chamfer / bbox diagonal (x 1e-3)",
                               "Speed against error: one point per method and setting", true));

}

// answers.md: the course's questions answered from the measured numbers.
std::string answers(const std::vector<Row>& rows, const std::string& in, const g::PointCloud& cloud,
                    const std::string& reference, const g::ReconstructOptions& base,
                    const g::MeshQualityOptions& quality) {
  std::ostringstream ans;
  const Row *d0 = find_row(rows, "mls-d0"), *d1 = find_row(rows, "mls-d1"), *d2 = find_row(rows, "mls-d2"), *cp = find_row(rows, "cgal-poisson");
  ans << "# Surface reconstruction: answers from this run\n\n"
      << "Input: " << in << " (" << cloud.points.rows() << " points); reference: " << reference
      << ". Numbers: `table.md` (Chamfer = symmetric mean point-to-surface distance, "
      << quality.samples << " samples per mesh).\n\n";
  if (d0 && d1) {
    const double c0 = d0->out.quality->chamfer, c1 = d1->out.quality->chamfer;
    const double s0 = d0->out.quality->signed_offset, s1 = d1->out.quality->signed_offset;
    ans << "## f0 against f1\n\n"
        << "At resolution " << base.resolution << " (voxel " << fmt(d1->out.reconstruction.grid.voxel_size)
        << ", support h = " << fmt(d1->out.reconstruction.mls_stats.radius) << "), f0 (degree 0) has Chamfer "
        << fmt(c0) << " and f1 (degree 1) " << fmt(c1) << ": f1 is "
        << (c1 < c0 ? "closer to the scan by " : "farther from the scan by ") << fmt(100 * std::abs(c0 - c1) / c0, "%.1f")
        << "%. Their mean signed offsets from the scan are " << fmt(s0) << " (f0) and " << fmt(s1)
        << " (f1; positive = outside). "
        << "f0 is a weighted average of the constraint values (Shepard): it cannot represent a slope, so inside "
           "the support it blends the +eps and -eps layers by their weights; on a convex part the inner (-eps) layer "
           "lies closer to a surface point than the outer one, gets more weight, and pushes the zero set outwards "
           "(inwards on a concave part); "
           "f1 fits a plane per point (it reproduces any linear field exactly), so its error is the plane's "
           "misfit to a curved surface, which pulls the zero set towards the centre of curvature. Both errors grow "
           "like curvature x h^2 and, as the signs above show"
        << ((s0 > 0) != (s1 > 0) ? " (opposite here)" : "") << ", they act in different directions; "
        << "the sweep rows show how f1's error depends on the support";
    const Row *r3 = find_row(rows, "mls-d1-r3s"), *r8 = find_row(rows, "mls-d1-r8s");
    if (r3 && r8)
      ans << " (Chamfer " << fmt(r3->out.quality->chamfer) << " at h = " << fmt(r3->out.reconstruction.mls_stats.radius)
          << ", " << fmt(r8->out.quality->chamfer) << " at h = " << fmt(r8->out.reconstruction.mls_stats.radius) << ")";
    ans << ". ";
    if (c1 < c0)
      ans << "Here f1's plane fit wins.\n\n";
    else if (r3 && r3->out.quality->chamfer < c0)
      ans << "On this scan, at the default support, f0's error is the smaller one; with the smaller support of "
             "mls-d1-r3s f1 beats f0.\n\n";
    else
      ans << "On this scan f0's error is the smaller one at every support tried.\n\n";
  }
  if (d1 && d2) {
    const double c1 = d1->out.quality->chamfer, c2 = d2->out.quality->chamfer;
    const double t1 = d1->out.reconstruction.total_seconds, t2 = d2->out.reconstruction.total_seconds;
    const Row* d2wide = find_row(rows, "mls-d2-r8s");
    ans << "## Does f2 do better?\n\n"
        << (c2 < c1 ? "Yes, on this input: " : "No, not on this input: ") << "f2 has Chamfer " << fmt(c2) << " against f1's "
        << fmt(c1) << " (" << (c2 < c1 ? "-" : "+") << fmt(100 * std::abs(c2 - c1) / c1, "%.1f") << "%), signed offset "
        << fmt(d2->out.quality->signed_offset) << " against " << fmt(d1->out.quality->signed_offset) << ", Hausdorff "
        << fmt(d2->out.quality->hausdorff) << " against " << fmt(d1->out.quality->hausdorff) << ", and costs "
        << fmt(t2 / t1, "%.2f") << "x f1's time (" << fmt(t2, "%.2f") << " s against " << fmt(t1, "%.2f")
        << " s). Why: the 10-term basis also represents curvature inside the support, which removes the "
           "curvature x h^2 bias that f0 and f1 share. Why not always: it needs at least 20 well-spread "
           "constraints per vertex (vertices given the outside value: "
        << d2->out.reconstruction.mls_stats.outside_vertices << " for f2 against " << d1->out.reconstruction.mls_stats.outside_vertices
        << " for f1), its system is ill-conditioned where the neighbours are nearly coplanar (a ridge keeps it finite), "
           "and a quadratic extrapolates badly where the data are one-sided: at the band's edge, across the scan's "
           "holes and at thin parts";
    ans << ".";
    const Row* noridge = find_row(rows, "mls-d2-r8s-ridge1e-6");
    auto describe = [&](const Row* r) {
      const bool broken = r->out.quality->chamfer > 2 * c2 ||
                          r->out.reconstruction.mesh.faces.rows() > 1.5 * d2->out.reconstruction.mesh.faces.rows();
      ans << r->setting.name << ": Chamfer " << fmt(r->out.quality->chamfer) << ", F-score "
          << fmt(r->out.quality->fscore, "%.3f") << ", " << r->out.reconstruction.mesh.faces.rows() << " triangles"
          << (broken ? " (spurious sheets: the fit breaks down)" : " (stable)");
    };
    if (d2wide && noridge) {
      ans << " With a wide support and the default ridge (1e-3), ";
      describe(d2wide);
      ans << "; with the same support and a ridge of 1e-6, ";
      describe(noridge);
      ans << ".";
    }
    ans << "\n\n";
  }
  if (d1 && cp) {
    ans << "## Against CGAL's Poisson\n\n"
        << "f1: " << fmt(d1->out.reconstruction.total_seconds, "%.2f") << " s, Chamfer " << fmt(d1->out.quality->chamfer)
        << "; CGAL Poisson: " << fmt(cp->out.reconstruction.total_seconds, "%.2f") << " s, Chamfer "
        << fmt(cp->out.quality->chamfer) << ".\n";
  }
  return ans.str();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vc3d-surface-experiment: MLS degrees 0/1/2, a small sweep and every reference "
               "method against a reference mesh; writes a table, pictures and the answers", "vc3d-surface-experiment"};
  vc3d::tools::CommonOptions opts;
  vc3d::tools::add_common_options(app, opts, false, true);
  std::string input, reference;
  bool quick = false, resume = false;
  app.add_option("--input", input, "Oriented point cloud PLY (default: the shipped bunny)");
  app.add_option("--reference", reference, "Reference mesh PLY (ground truth)")->required();
  app.add_flag("--quick", quick, "Fewer settings (degrees 0/1/2 at resolution 96, two references)");
  app.add_flag("--resume", resume,
               "Continue an interrupted experiment in --output-dir: its finished runs (runs/<name>/metrics.json) "
               "are read back, the others run");
  return vc3d::tools::tool_main(app, argc, argv, [&] {
    vc3d::tools::configure_threads(opts.threads);
    auto config = vc3d::tools::load_config(opts, "{}");
    g::ReconstructOptions base;
    vc3d::tools::surface::read_reconstruct_options(config, base);
    base.resolution = config.get<int>("resolution", quick ? 96 : 128);
    g::MeshQualityOptions quality;
    quality.samples = config.get<int>("metrics.samples", quick ? 30000 : 100000);
    quality.seed = config.get<std::uint32_t>("metrics.seed", quality.seed);
    const int image_size = config.get<int>("images.size", 400);
    vc3d::tools::check_count("images.size", image_size, 64, 4096);
    vc3d::tools::check_count("metrics.samples", quality.samples, 1, 100000000);
    config.check_all_used();
    g::validate(base);

    // Every input is read and checked before anything is written.
    const std::string in = input.empty() ? vc3d::tools::data_path("bunny/bunny_3dvc_hw2_normals.ply").string() : input;
    const g::PointCloud cloud = g::read_ply_points(in);
    const g::TriangleMesh ref = g::read_ply_mesh(reference);
    const std::vector<Setting> settings = make_settings(base, quick);
    const std::filesystem::path runs = opts.output_dir / "runs";
    const nlohmann::json description = describe_experiment(in, reference, quick, config);
    std::map<std::string, Row> finished;
    if (resume) finished = read_finished(settings, runs, description);  // bad: exit 2

    vc3d::tools::begin_run(opts, config, vc3d::tools::RunStart{resume, "--resume to continue it"});
    std::filesystem::create_directories(runs);
    s::write_json(runs / "experiment.json", description);
    if (resume)
      std::cerr << "vc3d-surface-experiment: resuming with " << finished.size() << " of " << settings.size()
                << " runs finished in " << runs.string() << "\n";
    const std::vector<Row> rows = run_settings(settings, std::move(finished), cloud, ref, quality, runs, image_size);
    write_tables(opts.output_dir, rows);
    write_pictures(opts.output_dir, cloud, rows, image_size);
    vc3d::write_text_atomically(opts.output_dir / "answers.md", answers(rows, in, cloud, reference, base, quality));
    std::cerr << "vc3d-surface-experiment: " << rows.size() << " runs -> " << opts.output_dir.string() << "\n";
    return 0;
  });
}
