#include "report_builder.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include <cmark-gfm-core-extensions.h>
#include <cmark-gfm.h>
#include <nlohmann/json.hpp>

#include "theory.h"
#include "vc3d/common/atomic_file.h"
#include "vc3d/geometry/ply_io.h"

namespace vc3d::report {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// ---------------------------------------------------------------- small text helpers

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read '" + path.string() + "'");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string trim(std::string s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  std::size_t i = 0;
  while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
  return s.substr(i);
}

std::string escape_html(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

// JSON placed inside <script type="application/json">: "</" must not close the element.
std::string script_safe(std::string s) {
  for (std::size_t p = 0; (p = s.find("</", p)) != std::string::npos; p += 3) s.replace(p, 2, "<\\/");
  return s;
}

// Inlined JavaScript: only a literal "</script" would end the element early.
std::string js_safe(std::string s) {
  for (std::size_t p = 0; (p = s.find("</script", p)) != std::string::npos; p += 9) s.replace(p, 8, "<\\/script");
  return s;
}

// Base64 (RFC 4648). Written here because it is a dozen lines and no kept library the project
// already links offers it as a plain function.
std::string base64(const void* data, std::size_t size) {
  static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const auto* bytes = static_cast<const unsigned char*>(data);
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  for (std::size_t i = 0; i < size; i += 3) {
    const unsigned v = bytes[i] << 16 | (i + 1 < size ? bytes[i + 1] << 8 : 0) |
                       (i + 2 < size ? bytes[i + 2] : 0);
    out += table[v >> 18 & 63];
    out += table[v >> 12 & 63];
    out += i + 1 < size ? table[v >> 6 & 63] : '=';
    out += i + 2 < size ? table[v & 63] : '=';
  }
  return out;
}

std::string format_number(double v) {
  if (std::isnan(v)) return "nan";
  std::ostringstream s;
  const double a = std::abs(v);
  if (v == std::floor(v) && a < 1e9) {
    s << static_cast<long long>(v);
  } else if (a != 0 && (a < 1e-3 || a >= 1e6)) {
    s.precision(3);
    s << std::scientific << v;
  } else {
    s.precision(4);
    s << v;
  }
  return s.str();
}

std::string scalar_text(const json& v) {
  if (v.is_number()) return format_number(v.get<double>());
  if (v.is_string()) return v.get<std::string>();
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_null()) return "";
  if (v.is_array() && v.size() <= 8) {
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + scalar_text(v[i]);
    return s + "]";
  }
  std::string dumped = v.dump();
  return dumped.size() > 80 ? dumped.substr(0, 77) + "..." : dumped;
}

std::string markdown_to_html(const std::string& text) {
  cmark_gfm_core_extensions_ensure_registered();
  cmark_parser* parser = cmark_parser_new(CMARK_OPT_DEFAULT);
  if (cmark_syntax_extension* table = cmark_find_syntax_extension("table")) {
    cmark_parser_attach_syntax_extension(parser, table);
  }
  cmark_parser_feed(parser, text.data(), text.size());
  cmark_node* doc = cmark_parser_finish(parser);
  char* html = cmark_render_html(doc, CMARK_OPT_DEFAULT, cmark_parser_get_syntax_extensions(parser));
  std::string out = html;
  free(html);
  cmark_node_free(doc);
  cmark_parser_free(parser);
  return out;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool contains_any(const std::string& key, std::initializer_list<const char*> words) {
  const std::string k = lower(key);
  for (const char* w : words) {
    if (k.find(w) != std::string::npos) return true;
  }
  return false;
}

// ---------------------------------------------------------------- sections

struct SectionInfo {
  Section section;
  const char* anchor;
  const char* title;
  const char* how_to_make;  // the command that produces a run of this section
};

const std::vector<SectionInfo>& sections() {
  static const std::vector<SectionInfo> list = {
      {Section::kVolumeRendering, "p1-render", "Problem 1: volume rendering of an SDF scene",
       "build/bin/vc3d-render --config configs/box.yaml --output-dir outputs/render"},
      {Section::kNerf, "p1-nerf", "Problem 1: neural radiance field (lego)",
       "build/bin/vc3d-nerf render --config configs/nerf_lego.yaml --output-dir outputs/nerf"},
      {Section::kPoints, "p2-points", "Problem 2: single image to point cloud",
       "build/bin/vc3d-cubes --output-dir outputs/cubes && build/bin/vc3d-points experiment "
       "--config configs/points.yaml --data outputs/cubes --output-dir outputs/points-experiment"},
      {Section::kSurface, "p3-surface", "Problem 3: surface reconstruction",
       "build/bin/vc3d-surface-experiment --reference "
       "../shared/data/bunny/stanford_reconstruction/bun_zipper.ply --output-dir outputs/surface-experiment"},
      {Section::kBenchmarks, "benchmarks", "Benchmarks", ""},
      {Section::kOther, "other", "Other runs", ""},
  };
  return list;
}

bool is_image(const fs::path& p) {
  const std::string e = lower(p.extension().string());
  return e == ".png" || e == ".gif" || e == ".jpg" || e == ".jpeg";
}

// ---------------------------------------------------------------- page assembly

struct Page {
  explicit Page(const ReportOptions& o) : options(o) {}
  const ReportOptions& options;
  std::ostringstream html, md, data;  // data: the <script type="application/json"> blocks
  ReportSummary summary;
  int next_id = 0;

  std::string new_id(const char* prefix) { return prefix + std::to_string(next_id++); }

  void data_block(const std::string& id, const json& value) {
    data << "<script type=\"application/json\" id=\"" << id << "\">" << script_safe(value.dump())
         << "</script>\n";
  }
};

std::string asset_name(const fs::path& file, const fs::path& root) {
  std::string rel = fs::relative(file, root).generic_string();
  for (char& c : rel) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '-' && c != '_') c = '_';
  }
  return rel;
}

void add_images(Page& page, const Run& run, const std::string& run_id) {
  if (run.images.empty()) return;
  page.html << "<div class=\"gallery\">\n";
  int shown = 0;
  for (const auto& image : run.images) {
    if (shown++ >= page.options.max_images_per_run) {
      page.html << "<p>" << (run.images.size() - page.options.max_images_per_run)
                << " more pictures in <code>" << escape_html(run.dir.string()) << "</code></p>";
      break;
    }
    const std::string caption = fs::relative(image, run.dir).generic_string();
    const std::string asset = "assets/" + run_id + "/" + asset_name(image, run.dir);
    std::error_code ec;
    fs::create_directories(page.options.output_dir / "assets" / run_id, ec);
    fs::copy_file(image, page.options.output_dir / asset, fs::copy_options::overwrite_existing, ec);
    const auto size = fs::file_size(image, ec);
    const bool wide = caption.find("grid") != std::string::npos && size > 200000;
    page.html << "<figure" << (wide ? " class=\"wide\"" : "") << ">";
    if (!ec && size <= page.options.max_image_bytes) {
      const std::string ext = lower(image.extension().string());
      const std::string mime = ext == ".gif" ? "image/gif" : ext == ".png" ? "image/png" : "image/jpeg";
      const std::string bytes = read_file(image);
      page.html << "<img alt=\"" << escape_html(caption) << "\" src=\"data:" << mime << ";base64,"
                << base64(bytes.data(), bytes.size()) << "\">";
    } else {
      page.html << "<a href=\"" << escape_html(asset) << "\">" << escape_html(caption) << "</a>";
    }
    page.html << "<figcaption>" << escape_html(caption) << "</figcaption></figure>\n";
    page.md << "![" << caption << "](" << asset << ") ";
    ++page.summary.images;
  }
  page.html << "</div>\n";
  page.md << "\n\n";
}

// A table from an array of objects: the union of their scalar keys as columns.
void table_from_rows(Page& page, const json& rows, const std::string& caption) {
  std::vector<std::string> columns;
  std::set<std::string> seen;
  for (const auto& row : rows) {
    for (const auto& [key, value] : row.items()) {
      if (!value.is_object() && seen.insert(key).second) columns.push_back(key);
    }
  }
  if (columns.empty()) return;
  page.html << "<table><caption>" << escape_html(caption) << "</caption><tr>";
  page.md << "\n**" << caption << "**\n\n|";
  for (const auto& c : columns) {
    page.html << "<th>" << escape_html(c) << "</th>";
    page.md << " " << c << " |";
  }
  page.html << "</tr>\n";
  page.md << "\n|";
  for (std::size_t i = 0; i < columns.size(); ++i) page.md << " --- |";
  page.md << "\n";
  std::size_t n = 0;
  for (const auto& row : rows) {
    if (++n > 300) break;
    page.html << "<tr>";
    page.md << "|";
    for (const auto& c : columns) {
      const std::string text = row.contains(c) ? scalar_text(row[c]) : "";
      page.html << (row.contains(c) && row[c].is_string() ? "<td class=\"key\">" : "<td>")
                << escape_html(text) << "</td>";
      page.md << " " << text << " |";
    }
    page.html << "</tr>\n";
    page.md << "\n";
  }
  page.html << "</table>\n";
  page.md << "\n";
  ++page.summary.tables;
}

// A scatter chart of an error-like field against a time-like field, when the rows have both.
void speed_error_chart(Page& page, const json& rows, const std::string& caption) {
  std::string time_key, label_key;
  std::vector<std::string> error_keys;
  for (const auto& [key, value] : rows.front().items()) {
    if (!value.is_number()) {
      if (value.is_string() && label_key.empty()) label_key = key;
      continue;
    }
    if (time_key.empty() && contains_any(key, {"time", "seconds", "minutes", "wall"})) {
      time_key = key;
    } else if (contains_any(key, {"psnr", "chamfer", "error", "hausdorff", "f_score", "fscore",
                                  "loss", "ssim"})) {
      error_keys.push_back(key);
    }
  }
  if (time_key.empty() || error_keys.empty()) return;
  for (const auto& error_key : error_keys) {
    std::map<std::string, json> by_label;
    for (const auto& row : rows) {
      if (!row.contains(time_key) || !row.contains(error_key) || !row[time_key].is_number() ||
          !row[error_key].is_number())
        continue;
      const std::string label = label_key.empty() ? error_key : scalar_text(row.value(label_key, json()));
      by_label[label].push_back({{"x", row[time_key]}, {"y", row[error_key]}});
    }
    if (by_label.empty()) continue;
    json datasets = json::array();
    for (auto& [label, points] : by_label) {
      datasets.push_back({{"label", label}, {"data", points}, {"showLine", points.size() > 1},
                          {"pointRadius", 4}});
    }
    const std::string id = page.new_id("chart");
    page.data_block(id, {{"type", "scatter"},
                         {"title", caption + ": " + error_key + " against " + time_key},
                         {"x_label", time_key},
                         {"y_label", error_key},
                         {"x_log", false},
                         {"datasets", datasets}});
    page.html << "<canvas class=\"vc3d-chart\" width=\"640\" height=\"360\" data-src=\"" << id
              << "\"></canvas>\n";
    ++page.summary.charts;
  }
}

void add_json(Page& page, const Run& run, const fs::path& file) {
  json value;
  try {
    value = json::parse(read_file(file));
  } catch (const std::exception& e) {
    page.html << "<p class=\"missing\">" << escape_html(file.filename().string())
              << " could not be read: " << escape_html(e.what()) << "</p>";
    return;
  }
  const std::string name = fs::relative(file, run.dir).generic_string();
  // Scalars first, as one key/value table; then every array of objects as its own table.
  json scalars = json::array();
  std::vector<std::pair<std::string, json>> row_tables;
  std::function<void(const json&, const std::string&)> walk = [&](const json& v, const std::string& path) {
    if (v.is_object()) {
      for (const auto& [key, child] : v.items()) walk(child, path.empty() ? key : path + "." + key);
    } else if (v.is_array() && !v.empty() && v.front().is_object()) {
      row_tables.emplace_back(path, v);
    } else if (!(v.is_array() && v.size() > 8)) {
      scalars.push_back({{"key", path}, {"value", scalar_text(v)}});
    }
  };
  walk(value, "");
  page.html << "<h4>" << escape_html(name) << "</h4>\n";
  page.md << "\n#### " << name << "\n";
  if (!scalars.empty()) table_from_rows(page, scalars, name);
  for (const auto& [path, rows] : row_tables) {
    table_from_rows(page, rows, name + (path.empty() ? "" : ": " + path));
    speed_error_chart(page, rows, name + (path.empty() ? "" : ": " + path));
  }
}

void add_csv(Page& page, const Run& run, const fs::path& file) {
  std::istringstream in(read_file(file));
  std::string line;
  if (!std::getline(in, line)) return;
  std::vector<std::string> header;
  {
    std::stringstream s(line);
    std::string cell;
    while (std::getline(s, cell, ',')) header.push_back(trim(cell));
  }
  if (header.size() < 2) return;
  std::vector<std::vector<double>> columns(header.size());
  while (std::getline(in, line)) {
    std::stringstream s(line);
    std::string cell;
    for (std::size_t c = 0; c < header.size(); ++c) {
      if (!std::getline(s, cell, ',')) cell.clear();
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      columns[c].push_back(end != cell.c_str() ? v : NAN);
    }
  }
  if (columns[0].empty()) return;
  const std::size_t rows = columns[0].size();
  const std::size_t stride = std::max<std::size_t>(1, rows / 1500);
  json datasets = json::array();
  bool positive = true;
  double lo = INFINITY, hi = 0;
  for (std::size_t c = 1; c < header.size() && datasets.size() < 8; ++c) {
    json points = json::array();
    for (std::size_t r = 0; r < rows; r += stride) {
      if (std::isnan(columns[0][r]) || std::isnan(columns[c][r])) continue;
      points.push_back({{"x", columns[0][r]}, {"y", columns[c][r]}});
      positive = positive && columns[c][r] > 0;
      lo = std::min(lo, columns[c][r]);
      hi = std::max(hi, columns[c][r]);
    }
    if (!points.empty()) {
      datasets.push_back({{"label", header[c]}, {"data", points}, {"showLine", true}, {"pointRadius", 0}});
    }
  }
  if (datasets.empty()) return;
  const std::string name = fs::relative(file, run.dir).generic_string();
  const std::string id = page.new_id("chart");
  page.data_block(id, {{"type", "scatter"}, {"title", name}, {"x_label", header[0]},
                       {"y_label", "value"}, {"y_log", positive && hi / lo > 100}, {"datasets", datasets}});
  page.html << "<canvas class=\"vc3d-chart\" width=\"640\" height=\"360\" data-src=\"" << id
            << "\"></canvas>\n";
  page.md << "- Chart of `" << name << "` (" << rows << " rows, columns: ";
  for (std::size_t c = 1; c < header.size(); ++c) page.md << (c > 1 ? ", " : "") << header[c];
  page.md << ") in index.html\n";
  ++page.summary.charts;
}

void add_ply(Page& page, const Run& run, const fs::path& file) {
  const std::string name = fs::relative(file, run.dir).generic_string();
  if (page.summary.views >= page.options.max_views) {
    page.html << "<p>3D file <code>" << escape_html(name) << "</code> (view limit reached)</p>\n";
    return;
  }
  std::vector<float> positions;
  std::vector<std::uint8_t> colours;
  std::vector<std::uint32_t> faces;
  std::string kind;
  try {
    geometry::Points points;
    geometry::Points rgb;
    try {
      geometry::TriangleMesh mesh = geometry::read_ply_mesh(file);
      if (mesh.faces.rows() <= page.options.max_faces) {
        points = mesh.vertices;
        faces.reserve(mesh.faces.size());
        for (Eigen::Index i = 0; i < mesh.faces.size(); ++i) faces.push_back(mesh.faces.data()[i]);
        kind = std::to_string(mesh.faces.rows()) + " triangles";
      } else {
        points = mesh.vertices;
        kind = std::to_string(mesh.faces.rows()) + " triangles, shown as vertices";
      }
    } catch (const std::exception&) {
      geometry::PlyReadOptions read_options;
      read_options.normalise_normals = false;
      geometry::PointCloud cloud = geometry::read_ply_points(file, read_options);
      points = cloud.points;
      rgb = cloud.colours;
      kind = std::to_string(points.rows()) + " points";
    }
    const Eigen::Index n = points.rows();
    const Eigen::Index stride =
        faces.empty() ? std::max<Eigen::Index>(1, (n + page.options.max_points - 1) / page.options.max_points) : 1;
    for (Eigen::Index i = 0; i < n; i += stride) {
      for (int k = 0; k < 3; ++k) positions.push_back(static_cast<float>(points(i, k)));
      if (rgb.rows() == n) {
        for (int k = 0; k < 3; ++k) {
          colours.push_back(static_cast<std::uint8_t>(std::clamp(rgb(i, k), 0.0, 1.0) * 255.0 + 0.5));
        }
      }
    }
  } catch (const std::exception& e) {
    page.html << "<p class=\"missing\">" << escape_html(name) << " could not be read: "
              << escape_html(e.what()) << "</p>\n";
    return;
  }
  if (positions.empty()) return;
  json data = {{"positions", base64(positions.data(), positions.size() * sizeof(float))}};
  if (!colours.empty()) data["colors"] = base64(colours.data(), colours.size());
  if (!faces.empty()) data["faces"] = base64(faces.data(), faces.size() * sizeof(std::uint32_t));
  const std::string id = page.new_id("view");
  page.data_block(id, data);
  page.html << "<figure><canvas class=\"vc3d-view\" data-src=\"" << id
            << "\" title=\"drag to rotate, scroll to zoom\"></canvas><figcaption>"
            << escape_html(name) << " (" << escape_html(kind) << ")</figcaption></figure>\n";
  page.md << "- 3D view of `" << name << "` (" << kind << ") in index.html\n";
  ++page.summary.views;
}

// PLY files worth a 3D view first: meshes, predictions and ground truth, then the rest.
std::vector<fs::path> ordered_plys(const std::vector<fs::path>& plys) {
  std::vector<fs::path> ordered = plys;
  auto rank = [](const fs::path& p) {
    const std::string n = lower(p.filename().string());
    if (n.find("mesh") != std::string::npos) return 0;
    if (n.find("pred") != std::string::npos || n.find("gt") != std::string::npos) return 1;
    return 2;
  };
  std::stable_sort(ordered.begin(), ordered.end(),
                   [&](const fs::path& a, const fs::path& b) { return rank(a) < rank(b); });
  return ordered;
}

void add_run(Page& page, const Run& run, const fs::path& common_root) {
  const std::string run_id = asset_name(run.dir, common_root.empty() ? run.dir.parent_path() : common_root);
  page.html << "<div class=\"run\"><h3>" << escape_html(run.dir.filename().string()) << "</h3>\n";
  page.md << "\n### " << run.dir.filename().string() << "\n\n";
  page.html << "<p>Folder <code>" << escape_html(run.dir.string()) << "</code></p>\n";
  if (!run.command.empty()) {
    page.html << "<div class=\"command\">" << escape_html(run.command) << "</div>\n";
    page.md << "```\n" << run.command << "\n```\n\n";
  }
  add_images(page, run, run_id);
  for (const auto& file : run.markdowns) {
    try {
      const std::string text = read_file(file);
      page.html << "<div class=\"markdown\">" << markdown_to_html(text) << "</div>\n";
      page.md << "\n" << text << "\n";
    } catch (const std::exception&) {
    }
  }
  for (const auto& file : run.jsons) add_json(page, run, file);
  for (const auto& file : run.csvs) {
    try {
      add_csv(page, run, file);
    } catch (const std::exception&) {
    }
  }
  int plys = 0;
  const auto ordered = ordered_plys(run.plys);
  if (!ordered.empty()) page.html << "<div class=\"gallery\">\n";
  for (const auto& file : ordered) {
    if (plys++ >= 6) {
      page.html << "<p>" << (ordered.size() - 6) << " more PLY files in the folder</p>\n";
      break;
    }
    add_ply(page, run, file);
  }
  if (!ordered.empty()) page.html << "</div>\n";
  const fs::path config = run.dir / "config.yaml";
  if (fs::exists(config)) {
    page.html << "<details><summary>Resolved config</summary><pre>" << escape_html(read_file(config))
              << "</pre></details>\n";
  }
  page.html << "</div>\n";
  ++page.summary.runs;
}

std::string read_web_asset(const fs::path& dir, const std::string& name) {
  const fs::path path = dir / name;
  if (!fs::exists(path)) {
    throw std::invalid_argument("report web asset '" + path.string() +
                                "' is missing (build the vc3d_report_web target, which runs npm ci)");
  }
  return read_file(path);
}

}  // namespace

std::string how_to_make(Section section) {
  for (const auto& info : sections()) {
    if (info.section == section) return info.how_to_make;
  }
  return {};
}

Section section_of_tool(const std::string& tool) {
  if (tool == "vc3d-render") return Section::kVolumeRendering;
  if (tool == "vc3d-nerf") return Section::kNerf;
  if (tool == "vc3d-points" || tool == "vc3d-cubes") return Section::kPoints;
  if (tool == "vc3d-reconstruct" || tool == "vc3d-surface-experiment") return Section::kSurface;
  if (tool.rfind("vc3d-bench", 0) == 0) return Section::kBenchmarks;
  return Section::kOther;
}

std::vector<Run> discover_runs(const std::vector<fs::path>& roots) {
  std::vector<Run> runs;
  for (const auto& root : roots) {
    if (!fs::is_directory(root)) {
      throw std::invalid_argument("run folder '" + root.string() + "' does not exist or is not a folder");
    }
    // Folders with command.txt are runs; every file goes to its nearest run ancestor.
    std::map<fs::path, Run> found;
    auto make_run = [&](const fs::path& dir) {
      Run run;
      run.dir = dir;
      if (fs::exists(dir / "command.txt")) {
        run.command = trim(read_file(dir / "command.txt"));
        run.tool = run.command.substr(0, run.command.find(' '));
      }
      run.section = section_of_tool(run.tool);
      found.emplace(dir, std::move(run));
    };
    std::vector<fs::path> files;
    for (auto it = fs::recursive_directory_iterator(root, fs::directory_options::skip_permission_denied);
         it != fs::recursive_directory_iterator(); ++it) {
      if (it.depth() > 5) {
        it.disable_recursion_pending();
        continue;
      }
      if (it->is_directory() && fs::exists(it->path() / "command.txt")) make_run(it->path());
      if (it->is_regular_file()) files.push_back(it->path());
    }
    if (fs::exists(root / "command.txt") || found.empty()) make_run(root);
    std::sort(files.begin(), files.end());
    for (const auto& file : files) {
      fs::path owner = file.parent_path();
      while (!found.count(owner) && owner != root && owner.has_parent_path()) owner = owner.parent_path();
      if (!found.count(owner)) continue;  // a file above every run (root without command.txt)
      Run& run = found.at(owner);
      const std::string ext = lower(file.extension().string());
      const std::string name = file.filename().string();
      if (!name.empty() && name[0] == '.') continue;  // temporaries
      if (is_image(file)) run.images.push_back(file);
      else if (ext == ".json") run.jsons.push_back(file);
      else if (ext == ".csv") run.csvs.push_back(file);
      else if (ext == ".ply") run.plys.push_back(file);
      else if (ext == ".md") run.markdowns.push_back(file);
    }
    for (auto& [dir, run] : found) {
      if (!run.images.empty() || !run.jsons.empty() || !run.csvs.empty() || !run.plys.empty() ||
          !run.markdowns.empty() || !run.command.empty()) {
        runs.push_back(std::move(run));
      }
    }
  }
  return runs;
}

ReportSummary build_report(const ReportOptions& options) {
  if (options.runs.empty()) throw std::invalid_argument("build_report: no run folders given");
  if (options.output_dir.empty()) throw std::invalid_argument("build_report: no output folder given");
  if (options.max_points < 1 || options.max_views < 0) {
    throw std::invalid_argument("build_report: max_points must be >= 1 and max_views >= 0");
  }
  const std::string three = read_web_asset(options.web_dir, "three.min.js");
  const std::string controls = read_web_asset(options.web_dir, "OrbitControls.js");
  const std::string chart = read_web_asset(options.web_dir, "chart.umd.js");
  const std::string runtime = read_web_asset(options.web_dir, "report.js");
  const std::string css = read_web_asset(options.web_dir, "report.css");

  const std::vector<Run> runs = discover_runs(options.runs);
  std::error_code ec;
  fs::create_directories(options.output_dir, ec);
  if (ec) throw std::runtime_error("cannot create '" + options.output_dir.string() + "': " + ec.message());

  Page page(options);
  page.md << "# " << options.title << "\n\n";
  fs::path common_root = options.runs.size() == 1 ? options.runs.front() : fs::path();
  std::map<Section, std::vector<const Run*>> by_section;
  for (const auto& run : runs) by_section[run.section].push_back(&run);

  page.html << "<nav>";
  for (const auto& info : sections()) {
    if (by_section.count(info.section) || *info.how_to_make) {
      page.html << "<a href=\"#" << info.anchor << "\">" << info.title << "</a>";
    }
  }
  page.html << "<a href=\"#theory\">Theory answers</a></nav>\n<main>\n";

  for (const auto& info : sections()) {
    const auto it = by_section.find(info.section);
    const bool empty = it == by_section.end() || it->second.empty();
    if (empty && !*info.how_to_make) continue;
    page.html << "<section id=\"" << info.anchor << "\"><h2>" << info.title << "</h2>\n";
    page.md << "\n## " << info.title << "\n";
    if (empty) {
      page.html << "<p class=\"missing\">No run of this kind was given. Make one with <code>"
                << escape_html(info.how_to_make) << "</code> and pass its folder to <code>vc3d-report --runs</code>.</p>\n";
      page.md << "\nNo run of this kind was given. Make one with `" << info.how_to_make
              << "` and pass its folder to `vc3d-report --runs`.\n";
      page.summary.missing.push_back(std::string(info.title) + ": " + info.how_to_make);
    } else {
      for (const Run* run : it->second) add_run(page, *run, common_root);
    }
    page.html << "</section>\n";
  }

  // Theory answers, with numbers computed by the library and citations of the measured runs.
  const TheoryAnswers theory = compute_theory_answers(runs);
  page.html << "<section id=\"theory\"><h2>Theory answers</h2>\n<div class=\"markdown\">"
            << markdown_to_html(theory.markdown) << "</div></section>\n";
  page.md << "\n## Theory answers\n\n" << theory.markdown << "\n";
  page.html << "</main>\n";

  std::ostringstream doc;
  doc << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>"
      << escape_html(options.title) << "</title>\n<style>\n" << css << "\n</style></head>\n<body>\n"
      << "<header><h1>" << escape_html(options.title) << "</h1></header>\n"
      << page.html.str() << page.data.str()
      << "<script>\n" << js_safe(three) << "\n</script>\n"
      << "<script>\n" << js_safe(controls) << "\n</script>\n"
      << "<script>\n" << js_safe(chart) << "\n</script>\n"
      << "<script>\n" << js_safe(runtime) << "\n</script>\n</body></html>\n";

  page.summary.html = options.output_dir / "index.html";
  page.summary.markdown = options.output_dir / "report.md";
  write_text_atomically(page.summary.html, doc.str());
  write_text_atomically(page.summary.markdown, page.md.str());
  return page.summary;
}

}  // namespace vc3d::report
