#pragma once
// The page being written by build_report: HTML and Markdown side by side, and the emitters every
// problem section uses (figures, tables, declared charts, 3D views, collapsed raw data).
// Internal to vc3d-report.

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "report_builder.h"

namespace vc3d::report {

/// A picture of a run, with its one-line caption; `reference` is the course's picture of the same
/// thing (shown beside it) and `psnr_db` their PSNR when it could be computed.
struct Figure {
  std::filesystem::path path;
  std::string caption;
  std::filesystem::path reference;
  std::optional<double> psnr_db;
};

/// A layer of a 3D view: a mesh (faces non-empty) or a cloud, in one colour or per-point colours.
struct ViewLayer {
  std::vector<float> positions;       // x, y, z per vertex
  std::vector<std::uint32_t> faces;   // three indices per triangle; empty for a cloud
  std::vector<std::uint8_t> colours;  // r, g, b per vertex, or empty
  std::string colour = "#2a6fdb";     // used when `colours` is empty
  std::string name;                   // legend entry
};

/// A 3D view; views with the same non-empty `group` share one camera.
struct ViewSpec {
  std::string key;      // what it shows (a P3 setting name, a cloud's name), for tests and links
  std::string caption;  // one line
  std::string group;
  bool z_up = false;
  std::vector<ViewLayer> layers;
};

struct Page {
  explicit Page(const ReportOptions& o) : options(o) {}
  const ReportOptions& options;
  std::ostringstream html, md, data;  // data: the <script type="application/json"> blocks
  ReportSummary summary;
  Section section = Section::kOther;
  int next_id = 0;

  std::string new_id(const char* prefix) { return prefix + std::to_string(next_id++); }
  void data_block(const std::string& id, const nlohmann::json& value);

  /// <h2>/<h3>/<h4> with an anchor, mirrored in Markdown.
  void heading(int level, const std::string& anchor, const std::string& text);
  /// Markdown text rendered into the page (cmark-gfm) and copied into the twin.
  void markdown(const std::string& text);
  /// A note for missing inputs, naming the command that makes them.
  void missing(const std::string& what, const std::string& command);
  /// A row of pictures, each embedded (or linked when too large) with its caption; a figure's
  /// reference picture sits beside it.
  void figures(const std::vector<Figure>& list, const std::string& run_id);
  /// A comparison table (HTML and Markdown).
  void table(const TableSpec& spec);
  /// A chart; its series are sorted by x. Throws std::logic_error for an axis without a unit.
  void chart(ChartSpec spec);
  /// Views laid out side by side.
  void views(const std::vector<ViewSpec>& list);
  /// "From <label>": the command (shortened; in full as its tooltip and in the Markdown) and the
  /// machine facts behind the pictures above it.
  void label(const std::string& text);
  /// Collapsed raw text (configs, metadata).
  void details(const std::string& summary_text, const std::string& body);
  void begin_block(const std::string& css_class) { html << "<div class=\"" << css_class << "\">\n"; }
  void end_block() { html << "</div>\n"; }
};

// ---------------------------------------------------------------- helpers shared by the sections

std::string read_file(const std::filesystem::path& path);
std::string trim(std::string s);
std::string lower(std::string s);
std::string escape_html(const std::string& s);
std::string markdown_to_html(const std::string& text);
std::string format_number(double v);
std::string fixed(double v, int digits);
/// Parsed JSON of a file, or null when missing or malformed.
nlohmann::json read_json(const std::filesystem::path& path);
/// A number at a '/'-separated path of `j` ("quality/chamfer"), or nullopt.
std::optional<double> number_at(const nlohmann::json& j, const std::string& path);
/// True when the positive values span at least `decades` decades (a log axis reads better).
bool spans_decades(const std::vector<double>& values, double decades = 1.0);
/// Reads a mesh or cloud PLY into a view layer, subsampled or decimated to the page's limits.
/// `max_faces` caps the triangles of a mesh. Returns nullopt when the file cannot be read.
std::optional<ViewLayer> ply_layer(const std::filesystem::path& file, int max_points, int max_faces,
                                   std::string* description);

/// The machine facts of a run: machine.json (cores, cpu; written by the demo) and the threads
/// recorded in its JSON outputs, as one line ("4 cores, 2 threads (Intel ...)").
std::string machine_facts(const Run& run, const nlohmann::json& threads_source = nullptr);
/// "`command` on <machine facts>": the label of a figure, table or chart made from `run`.
std::string run_label(const Run& run, const nlohmann::json& threads_source = nullptr);
/// True when the run was made in a quick form (a --quick flag, or machine.json's "quick").
bool is_quick(const Run& run);
/// The stem of the run's --config argument ("box" for configs/box.yaml), or "".
std::string config_name(const Run& run);
/// The first word after the tool in the command ("train" for `vc3d-points train ...`).
std::string subcommand(const Run& run);
/// The run's file whose path relative to the run folder is `relative`, or "".
std::filesystem::path run_file(const Run& run, const std::string& relative);
/// Raw data of a run for a collapsed block: command, machine facts, config.yaml, small JSON files.
void run_details(Page& page, const Run& run);
/// The run's name for asset folders.
std::string run_id(const Run& run);

}  // namespace vc3d::report
