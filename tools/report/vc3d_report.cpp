// vc3d-report: builds one offline HTML page (and a Markdown twin) from finished run folders.

#include <iostream>
#include <sstream>

#include "report_builder.h"
#include "tool_main.h"

namespace {

constexpr const char* kDefaultConfig = R"(
title: vc3d report
max_points: 20000
max_faces: 20000
max_total_faces: 160000
reference_dir: ""
)";

std::vector<std::filesystem::path> split_runs(const std::string& list) {
  std::vector<std::filesystem::path> runs;
  std::stringstream s(list);
  std::string item;
  while (std::getline(s, item, ',')) {
    if (!item.empty()) runs.emplace_back(item);
  }
  return runs;
}

std::filesystem::path default_web_dir() {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share" / "vc3d" / "web";
    if (fs::exists(installed / "report.js")) return installed;
  }
  return VC3D_REPORT_WEB_DIR;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vc3d-report: one self-contained HTML report (index.html, with report.md beside it) "
               "from finished run folders of vc3d's tools"};
  vc3d::tools::CommonOptions opts;
  vc3d::tools::add_common_options(app, opts, /*config_required=*/false);
  std::string runs;
  std::filesystem::path web_dir;
  app.add_option("--runs", runs, "Comma-separated run folders (or folders of runs), e.g. outputs/render,outputs/surface")
      ->required();
  app.add_option("--web-dir", web_dir, "Folder of the inlined browser libraries (default: the build's)");
  return vc3d::tools::tool_main(app, argc, argv, [&] {
    auto config = vc3d::tools::load_config(opts, kDefaultConfig);
    vc3d::report::ReportOptions options;
    options.runs = split_runs(runs);
    if (options.runs.empty()) throw vc3d::tools::UsageError("--runs names no folder");
    options.output_dir = opts.output_dir;
    options.web_dir = web_dir.empty() ? default_web_dir() : web_dir;
    options.title = config.get<std::string>("title", options.title);
    options.max_points = config.get<int>("max_points", options.max_points);
    options.max_faces = config.get<int>("max_faces", options.max_faces);
    options.max_total_faces = config.get<int>("max_total_faces", options.max_total_faces);
    // The course's ta_images: the configured folder, else the shared data's copy when present.
    const std::string reference = config.get<std::string>("reference_dir", "");
    options.reference_dir = reference.empty() ? std::filesystem::path(VC3D_REFERENCE_IMAGES_DIR)
                                                : std::filesystem::path(reference);
    if (!reference.empty() && !std::filesystem::is_directory(options.reference_dir)) {
      throw vc3d::tools::UsageError("reference_dir '" + reference + "' is not a folder (expected the course's ta_images)");
    }
    if (!std::filesystem::is_directory(options.reference_dir)) options.reference_dir.clear();
    config.check_all_used();
    vc3d::tools::configure_threads(opts.threads);
    const auto summary = vc3d::report::build_report(options);
    vc3d::tools::write_resolved_config(opts, config);
    std::cerr << "vc3d-report: " << summary.runs << " runs, " << summary.images << " pictures, "
              << summary.views << " 3D views, " << summary.charts.size() << " charts, " << summary.tables.size()
              << " tables\n";
    for (const auto& missing : summary.missing) std::cerr << "vc3d-report: missing " << missing << "\n";
    std::cout << std::filesystem::absolute(summary.html).string() << "\n";
    return 0;
  });
}
