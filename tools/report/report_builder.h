#pragma once
// The report builder behind vc3d-report: gathers finished run folders (each tool writes
// command.txt, config.yaml, metrics.json, PNG/GIF pictures, CSV logs and PLY clouds and meshes)
// into one self-contained offline HTML page and a Markdown twin.

#include <filesystem>
#include <string>
#include <vector>

namespace vc3d::report {

/// The course problem a run belongs to, decided by the tool named in its command.txt.
enum class Section { kVolumeRendering, kNerf, kPoints, kSurface, kBenchmarks, kOther };

/// Options of build_report.
struct ReportOptions {
  std::vector<std::filesystem::path> runs;  // run folders, or folders holding run folders
  std::filesystem::path output_dir;         // gets index.html, report.md and assets/
  std::filesystem::path web_dir;            // three.min.js, OrbitControls.js, chart.umd.js, report.js/css
  std::string title = "vc3d report";        // page title
  int max_points = 20000;                   // points per 3D view (uniform subsample beyond)
  int max_faces = 80000;                    // triangles per 3D view (meshes beyond are shown as points)
  int max_views = 12;                       // 3D views in the page (browsers cap WebGL contexts)
  int max_images_per_run = 24;              // pictures shown per run
  std::size_t max_image_bytes = 8u << 20;   // larger pictures are linked, not embedded
};

/// What build_report wrote.
struct ReportSummary {
  std::filesystem::path html;      // <output_dir>/index.html
  std::filesystem::path markdown;  // <output_dir>/report.md
  int runs = 0, images = 0, views = 0, charts = 0, tables = 0;
  std::vector<std::string> missing;  // sections with no run, each naming the command that makes one
};

/// One run folder as found on disk.
struct Run {
  std::filesystem::path dir;
  std::string tool;     // first word of command.txt ("vc3d-render", ...), or "" when absent
  std::string command;  // command.txt's contents, trimmed
  Section section = Section::kOther;
  std::vector<std::filesystem::path> images, jsons, csvs, plys, markdowns;
};

/// Finds the runs under `roots`: a folder with command.txt is a run; files in its sub-folders that
/// have no command.txt of their own belong to it. A root without any command.txt is one run.
/// Throws std::invalid_argument naming a root that does not exist or is not a folder.
std::vector<Run> discover_runs(const std::vector<std::filesystem::path>& roots);

/// The section of a tool name ("vc3d-nerf" -> kNerf; "vc3d-bench-..." -> kBenchmarks).
Section section_of_tool(const std::string& tool);

/// The command that produces a run of `section` ("" for benchmarks and other runs).
std::string how_to_make(Section section);

/// Builds the report. Throws std::invalid_argument for bad options (no runs, missing web assets)
/// and std::runtime_error when an output cannot be written. Unreadable run files are skipped with
/// a note in the page, never fatal.
ReportSummary build_report(const ReportOptions& options);

}  // namespace vc3d::report
