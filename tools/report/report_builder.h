#pragma once
// The report builder behind vc3d-report: turns finished run folders (each tool writes
// command.txt, config.yaml, metrics JSON, PNG/GIF pictures, CSV logs and PLY clouds and meshes;
// the benchmarks print JSON that the demo saves beside a command.txt) into an answer sheet for
// the course text: per problem, in the course's order, each question's deliverables with
// captions, one comparison table, the theory answers, speed-against-error charts declared by
// the section that owns the data, and interactive 3D views. One self-contained offline HTML
// page and a Markdown twin.

#include <filesystem>
#include <string>
#include <vector>

namespace vc3d::report {

/// The course problem a run belongs to, decided by the tool named in its command.txt.
enum class Section { kProblem1, kProblem2, kProblem3, kOther };

/// Options of build_report.
struct ReportOptions {
  std::vector<std::filesystem::path> runs;  // run folders, or folders holding run folders; a run
                                            // given later replaces an earlier one of the same kind
  std::filesystem::path output_dir;         // gets index.html, report.md and assets/
  std::filesystem::path web_dir;            // three.min.js, OrbitControls.js, chart.umd.js, report.js/css
  std::filesystem::path reference_dir;      // the course's ta_images/ (grid_vis.png, ...); "" or
                                            // missing: no comparison with the course's pictures
  std::string title = "vc3d report";        // page title
  int max_points = 20000;                   // points per 3D view (uniform subsample beyond)
  int max_faces = 20000;                    // triangles per 3D view (larger meshes are decimated)
  int max_total_faces = 160000;             // triangles over all 3D views of one problem
  std::size_t max_image_bytes = 8u << 20;   // larger pictures are linked, not embedded
};

/// A chart axis: what is plotted and in which unit.
struct Axis {
  std::string label;  // "samples per ray"
  std::string unit;   // "dB", "s", "rays/s", "1" for counts and ratios
  bool log = false;   // logarithmic scale
};

/// One series of a chart; x ascending (build_report sorts), y of the same length.
struct Series {
  std::string name;
  std::vector<double> x, y;
  std::vector<std::string> labels;  // per point (a setting name), or empty
};

/// A chart as the section owning its data declares it.
struct ChartSpec {
  std::string title;
  std::string capability;  // "rendering", "nerf", "points", "surface" for a speed-against-error
                           // chart of that capability; "" for other charts (training curves)
  Axis x, y;
  std::vector<Series> series;
  bool lines = true;       // join each series' points (curves); false: scatter
  std::string source;      // the file(s) its numbers come from
  std::string label;       // the command and machine facts that produced them
};

/// A comparison table.
struct TableSpec {
  std::string id;  // HTML id, e.g. "p3-table"
  std::string title;
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> row_keys;  // per row, e.g. the setting a P3 row names ("" for none)
  std::string label;                  // the command(s) and machine facts behind it
};

/// What build_report wrote.
struct ReportSummary {
  std::filesystem::path html;      // <output_dir>/index.html
  std::filesystem::path markdown;  // <output_dir>/report.md
  int runs = 0, images = 0, views = 0;
  std::vector<std::pair<Section, ChartSpec>> charts;  // every chart, in page order
  std::vector<std::pair<Section, TableSpec>> tables;  // every comparison table, in page order
  std::vector<std::string> view_keys;                 // per 3D view: the setting or cloud it shows
  std::vector<std::string> missing;  // what no run was given for, each naming the command that makes one
};

/// One run folder as found on disk.
struct Run {
  std::filesystem::path dir;
  std::string tool;     // first word of command.txt ("vc3d-render", ...), or "" when absent
  std::string command;  // command.txt's contents, trimmed
  Section section = Section::kOther;
  int order = 0;        // position in discovery order (later --runs folders come later)
  std::vector<std::filesystem::path> images, jsons, csvs, plys, markdowns;
};

/// Finds the runs under `roots`: a folder with command.txt is a run; files in its sub-folders that
/// have no command.txt of their own belong to it. A root without any command.txt is one run.
/// Throws std::invalid_argument naming a root that does not exist or is not a folder.
std::vector<Run> discover_runs(const std::vector<std::filesystem::path>& roots);

/// The section of a tool name: vc3d-render, vc3d-nerf and the rendering and NeRF benchmarks ->
/// kProblem1; vc3d-cubes, vc3d-points, vc3d-bench-points -> kProblem2; vc3d-reconstruct,
/// vc3d-surface-experiment, vc3d-bench-surface -> kProblem3; anything else kOther.
Section section_of_tool(const std::string& tool);

/// Builds the report. Throws std::invalid_argument for bad options (no runs, missing web assets)
/// and std::runtime_error when an output cannot be written. Unreadable run files are skipped with
/// a note in the page, never fatal.
ReportSummary build_report(const ReportOptions& options);

}  // namespace vc3d::report
