#include "report_page.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numeric>
#include <stdexcept>

#include <cmark-gfm-core-extensions.h>
#include <cmark-gfm.h>

#include "cluster_vertices.h"
#include "vc3d/geometry/ply_io.h"

namespace vc3d::report {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// JSON placed inside <script type="application/json">: "</" must not close the element.
std::string script_safe(std::string s) {
  for (std::size_t p = 0; (p = s.find("</", p)) != std::string::npos; p += 3) s.replace(p, 2, "<\\/");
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

std::string axis_title(const Axis& a) { return a.unit == "1" || a.unit.empty() ? a.label : a.label + " (" + a.unit + ")"; }

// A label for the page: each `command` shortened to its tool and subcommand (the full label is
// the element's tooltip and sits in the Markdown twin and the raw data).
std::string short_label(const std::string& label) {
  std::string out;
  std::size_t p = 0;
  while (true) {
    const std::size_t a = label.find('`', p);
    if (a == std::string::npos) break;
    const std::size_t b = label.find('`', a + 1);
    if (b == std::string::npos) break;
    out += label.substr(p, a - p);
    std::stringstream words(label.substr(a + 1, b - a - 1));
    std::string w, shown;
    int kept = 0;
    bool more = false;
    while (words >> w) {
      if (kept < 2 && w.rfind("-", 0) != 0) {
        shown += (kept ? " " : "") + w;
        ++kept;
      } else {
        more = true;
      }
      if (kept == 2 || w.rfind("-", 0) == 0) {
        while (words >> w) more = true;
      }
    }
    out += "`" + shown + (more ? " ...`" : "`");
    p = b + 1;
  }
  return out + label.substr(p);
}

std::string label_html(const std::string& label) {
  std::string inner = markdown_to_html("From " + short_label(label));
  // Drop the paragraph wrapper: the label is one line.
  if (inner.rfind("<p>", 0) == 0) inner = inner.substr(3, inner.rfind("</p>") - 3);
  return "<div class=\"label\" title=\"" + escape_html("From " + label) + "\">" + inner + "</div>";
}

std::string md_cell(std::string s) {
  for (std::size_t p = 0; (p = s.find('|', p)) != std::string::npos; p += 2) s.replace(p, 1, "\\|");
  return s;
}

// Width and height from a PNG's IHDR or a GIF's logical screen descriptor; (0, 0) otherwise.
std::pair<int, int> picture_size(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  unsigned char b[24] = {};
  in.read(reinterpret_cast<char*>(b), sizeof b);
  if (in.gcount() >= 24 && b[0] == 0x89 && b[1] == 'P') {
    return {b[16] << 24 | b[17] << 16 | b[18] << 8 | b[19], b[20] << 24 | b[21] << 16 | b[22] << 8 | b[23]};
  }
  if (in.gcount() >= 10 && b[0] == 'G' && b[1] == 'I' && b[2] == 'F') return {b[6] | b[7] << 8, b[8] | b[9] << 8};
  return {0, 0};
}

}  // namespace

// ---------------------------------------------------------------- helpers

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

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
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

std::string fixed(double v, int digits) {
  std::ostringstream s;
  s.precision(digits);
  s << std::fixed << v;
  return s.str();
}

json read_json(const fs::path& path) {
  if (path.empty() || !fs::exists(path)) return nullptr;
  try {
    return json::parse(read_file(path));
  } catch (const std::exception&) {
    return nullptr;
  }
}

std::optional<double> number_at(const json& j, const std::string& path) {
  const json* at = &j;
  std::stringstream s(path);
  std::string key;
  while (std::getline(s, key, '/')) {
    if (!at->is_object() || !at->contains(key)) return std::nullopt;
    at = &(*at)[key];
  }
  if (!at->is_number()) return std::nullopt;
  return at->get<double>();
}

bool spans_decades(const std::vector<double>& values, double decades) {
  double lo = INFINITY, hi = 0;
  for (double v : values) {
    if (!(v > 0)) return false;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  return hi > 0 && hi / lo >= std::pow(10.0, decades);
}

std::optional<ViewLayer> ply_layer(const fs::path& file, int max_points, int max_faces, std::string* description) {
  ViewLayer layer;
  try {
    geometry::Points points;
    geometry::Points rgb;
    bool mesh_read = false;
    try {
      geometry::TriangleMesh mesh = geometry::read_ply_mesh(file);
      if (mesh.faces.rows() > 0) {
        const auto original = mesh.faces.rows();
        if (original > max_faces) mesh = cluster_vertices(mesh, max_faces);
        points = mesh.vertices;
        layer.faces.assign(mesh.faces.data(), mesh.faces.data() + mesh.faces.size());
        if (description) {
          *description = std::to_string(original) + " triangles" +
                         (original > max_faces ? ", shown decimated to " + std::to_string(mesh.faces.rows()) : "");
        }
        mesh_read = true;
      }
    } catch (const std::exception&) {
    }
    if (!mesh_read) {
      geometry::PlyReadOptions read_options;
      read_options.normalise_normals = false;
      geometry::PointCloud cloud = geometry::read_ply_points(file, read_options);
      points = cloud.points;
      rgb = cloud.colours;
      if (description) {
        *description = std::to_string(points.rows()) + " points" +
                       (points.rows() > max_points ? ", " + std::to_string(max_points) + " shown" : "");
      }
    }
    const Eigen::Index n = points.rows();
    const Eigen::Index stride =
        layer.faces.empty() ? std::max<Eigen::Index>(1, (n + max_points - 1) / std::max(max_points, 1)) : 1;
    for (Eigen::Index i = 0; i < n; i += stride) {
      for (int k = 0; k < 3; ++k) layer.positions.push_back(static_cast<float>(points(i, k)));
      if (rgb.rows() == n) {
        for (int k = 0; k < 3; ++k) {
          layer.colours.push_back(static_cast<std::uint8_t>(std::clamp(rgb(i, k), 0.0, 1.0) * 255.0 + 0.5));
        }
      }
    }
  } catch (const std::exception&) {
    return std::nullopt;
  }
  if (layer.positions.empty()) return std::nullopt;
  return layer;
}

fs::path run_file(const Run& run, const std::string& relative) {
  const fs::path p = run.dir / relative;
  return fs::exists(p) ? p : fs::path();
}

std::string machine_facts(const Run& run, const json& threads_source) {
  const json machine = read_json(run.dir / "machine.json");
  std::string out;
  if (machine.is_object() && machine.contains("cores")) out = (machine["cores"].is_number() ? format_number(machine["cores"].get<double>()) : machine["cores"].dump()) + " cores";
  std::optional<double> threads;
  if (!threads_source.is_null()) threads = number_at(threads_source, "threads");
  if (!threads) {
    for (const auto& name : {"metrics.json", "table.json", "result.json", "scene.json"}) {
      if ((threads = number_at(read_json(run.dir / name), "threads"))) break;
    }
  }
  if (!threads && machine.is_object()) threads = number_at(machine, "threads");
  if (threads) out += (out.empty() ? "" : ", ") + format_number(*threads) + (*threads == 1 ? " thread" : " threads");
  if (machine.is_object() && machine.contains("cpu") && machine["cpu"].is_string()) {
    out += " (" + machine["cpu"].get<std::string>() + ")";
  }
  return out.empty() ? "machine not recorded" : out;
}

std::string run_label(const Run& run, const json& threads_source) {
  std::string command = run.command.empty() ? run.dir.string() : run.command;
  if (command.size() > 400) command = command.substr(0, 397) + "...";
  return "`" + command + "` on " + machine_facts(run, threads_source) + (is_quick(run) ? " (quick form)" : "");
}

bool is_quick(const Run& run) {
  if (run.command.find("--quick") != std::string::npos) return true;
  const json machine = read_json(run.dir / "machine.json");
  return machine.is_object() && machine.value("quick", false);
}

std::string config_name(const Run& run) {
  const auto p = run.command.find("--config");
  if (p == std::string::npos) return "";
  std::string rest = trim(run.command.substr(p + 8));
  if (!rest.empty() && rest[0] == '=') rest = rest.substr(1);
  const std::string value = rest.substr(0, rest.find(' '));
  return fs::path(value).stem().string();
}

std::string subcommand(const Run& run) {
  std::stringstream s(run.command);
  std::string tool, sub;
  s >> tool >> sub;
  return sub.rfind("--", 0) == 0 ? "" : sub;
}

std::string run_id(const Run& run) {
  std::string id = run.dir.parent_path().filename().string() + "_" + run.dir.filename().string();
  for (char& c : id) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '_';
  }
  return id;
}

void run_details(Page& page, const Run& run) {
  std::ostringstream body;
  body << "folder: " << run.dir.string() << "\ncommand: " << run.command << "\nmachine: " << machine_facts(run) << "\n";
  const fs::path config = run.dir / "config.yaml";
  if (fs::exists(config)) body << "\n--- config.yaml (resolved)\n" << read_file(config);
  for (const auto& file : run.jsons) {
    if (fs::file_size(file) > 24000) {
      body << "\n--- " << fs::relative(file, run.dir).generic_string() << ": " << fs::file_size(file)
           << " bytes, not shown\n";
      continue;
    }
    if (file.parent_path() != run.dir && file.filename() != "meta.json") continue;
    body << "\n--- " << fs::relative(file, run.dir).generic_string() << "\n" << read_file(file) << "\n";
  }
  page.details("Raw data of " + run.dir.parent_path().filename().string() + "/" + run.dir.filename().string(), body.str());
}

// ---------------------------------------------------------------- Page

void Page::data_block(const std::string& id, const json& value) {
  data << "<script type=\"application/json\" id=\"" << id << "\">" << script_safe(value.dump()) << "</script>\n";
}

void Page::heading(int level, const std::string& anchor, const std::string& text) {
  html << "<h" << level << (anchor.empty() ? "" : " id=\"" + anchor + "\"") << ">" << escape_html(text) << "</h"
       << level << ">\n";
  md << "\n" << std::string(level, '#') << " " << text << "\n\n";
}

void Page::markdown(const std::string& text) {
  html << "<div class=\"markdown\">" << markdown_to_html(text) << "</div>\n";
  md << text << "\n\n";
}

void Page::missing(const std::string& what, const std::string& command) {
  html << "<p class=\"missing\">No run gave " << escape_html(what) << ". Make one with <code>" << escape_html(command)
       << "</code> and pass its folder to <code>vc3d-report --runs</code>.</p>\n";
  md << "_No run gave " << what << ". Make one with `" << command << "` and pass its folder to `vc3d-report --runs`._\n\n";
  summary.missing.push_back(what + ": " + command);
}

void Page::figures(const std::vector<Figure>& list, const std::string& run_id) {
  if (list.empty()) return;
  html << "<div class=\"gallery\">\n";
  auto one = [&](const fs::path& image, const std::string& caption, const std::string& prefix, bool reference) {
    const std::string asset = "assets/" + prefix + "/" + image.filename().string();
    std::error_code ec;
    fs::create_directories(options.output_dir / "assets" / prefix, ec);
    fs::copy_file(image, options.output_dir / asset, fs::copy_options::overwrite_existing, ec);
    const auto size = fs::file_size(image, ec);
    // Pictures far from square (grids of views, side-by-side tiles) are shown wider.
    const auto [w, h] = picture_size(image);
    const bool wide = w > 0 && h > 0 && (w > 1.6 * h || h > 1.6 * w);
    html << "<figure class=\"" << (reference ? "reference" : "") << (wide ? " wide" : "") << "\">";
    if (!ec && size <= options.max_image_bytes) {
      const std::string ext = lower(image.extension().string());
      const std::string mime = ext == ".gif" ? "image/gif" : ext == ".png" ? "image/png" : "image/jpeg";
      const std::string bytes = read_file(image);
      html << "<img alt=\"" << escape_html(caption) << "\" src=\"data:" << mime << ";base64,"
           << base64(bytes.data(), bytes.size()) << "\">";
    } else {
      html << "<a href=\"" << escape_html(asset) << "\">" << escape_html(image.filename().string()) << "</a>";
    }
    html << "<figcaption>" << escape_html(caption) << "</figcaption></figure>\n";
    md << "![" << caption << "](" << asset << ")\n";
    ++summary.images;
  };
  for (const auto& f : list) {
    if (!f.reference.empty()) html << "<div class=\"pair\">";
    one(f.path, f.caption, run_id, false);
    if (!f.reference.empty()) {
      one(f.reference,
          "the course's " + f.reference.filename().string() +
              (f.psnr_db ? " (PSNR against it " + fixed(*f.psnr_db, 2) + " dB)" : ""),
          "reference", true);
      html << "</div>";
    }
  }
  html << "</div>\n";
  md << "\n";
}

void Page::table(const TableSpec& spec) {
  html << "<table" << (spec.id.empty() ? "" : " id=\"" + spec.id + "\"") << " class=\"compare\"><caption>"
       << escape_html(spec.title) << "</caption>\n<tr>";
  md << "**" << spec.title << "**\n\n|";
  for (const auto& c : spec.columns) {
    html << "<th>" << escape_html(c) << "</th>";
    md << " " << md_cell(c) << " |";
  }
  html << "</tr>\n";
  md << "\n|";
  for (std::size_t i = 0; i < spec.columns.size(); ++i) md << " --- |";
  md << "\n";
  for (std::size_t r = 0; r < spec.rows.size(); ++r) {
    const std::string key = r < spec.row_keys.size() ? spec.row_keys[r] : "";
    html << "<tr" << (key.empty() ? "" : " data-key=\"" + escape_html(key) + "\"") << ">";
    md << "|";
    for (std::size_t c = 0; c < spec.columns.size(); ++c) {
      const std::string cell = c < spec.rows[r].size() ? spec.rows[r][c] : "";
      html << "<td" << (c == 0 ? " class=\"key\"" : "") << ">" << escape_html(cell) << "</td>";
      md << " " << md_cell(cell) << " |";
    }
    html << "</tr>\n";
    md << "\n";
  }
  html << "</table>\n";
  md << "\n";
  if (!spec.label.empty()) {
    html << label_html(spec.label) << "\n";
    md << "_From " << spec.label << "_\n\n";
  }
  summary.tables.emplace_back(section, spec);
}

void Page::chart(ChartSpec spec) {
  if (spec.x.unit.empty() || spec.y.unit.empty()) {
    throw std::logic_error("chart '" + spec.title + "' declares an axis without a unit");
  }
  json datasets = json::array();
  for (auto& s : spec.series) {
    std::vector<std::size_t> order(s.x.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return s.x[a] < s.x[b]; });
    Series sorted;
    sorted.name = s.name;
    json points = json::array();
    for (std::size_t i : order) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      if ((spec.x.log && s.x[i] <= 0) || (spec.y.log && s.y[i] <= 0)) continue;
      sorted.x.push_back(s.x[i]);
      sorted.y.push_back(s.y[i]);
      json p = {{"x", s.x[i]}, {"y", s.y[i]}};
      if (i < s.labels.size()) {
        sorted.labels.push_back(s.labels[i]);
        p["label"] = s.labels[i];
      }
      points.push_back(p);
    }
    s = sorted;
    if (!points.empty()) datasets.push_back({{"label", s.name}, {"data", points}});
  }
  spec.series.erase(std::remove_if(spec.series.begin(), spec.series.end(), [](const Series& s) { return s.x.empty(); }),
                    spec.series.end());
  if (spec.series.empty()) return;
  const std::string id = new_id("chart");
  data_block(id, {{"title", spec.title}, {"x_label", axis_title(spec.x)}, {"y_label", axis_title(spec.y)},
                  {"x_log", spec.x.log}, {"y_log", spec.y.log}, {"lines", spec.lines}, {"datasets", datasets}});
  // Speed-against-error charts carry more series (methods, peers) than training curves.
  const bool large = !spec.capability.empty();
  html << "<figure class=\"chart" << (large ? " large" : "") << "\"><canvas class=\"vc3d-chart\" width=\""
       << (large ? 640 : 430) << "\" height=\"" << (large ? 340 : 290) << "\" data-src=\"" << id << "\""
       << (spec.capability.empty() ? "" : " data-capability=\"" + spec.capability + "\"") << "></canvas>";
  if (!spec.label.empty()) html << "<figcaption>" << label_html(spec.label) << "</figcaption>";
  html << "</figure>\n";
  md << "- Chart (in index.html): " << spec.title << "; x: " << axis_title(spec.x) << (spec.x.log ? ", log" : "")
     << ", y: " << axis_title(spec.y) << (spec.y.log ? ", log" : "") << "; series:";
  for (const auto& s : spec.series) {
    md << " " << s.name << " [";
    for (std::size_t i = 0; i < s.x.size() && i < 12; ++i) {
      md << (i ? ", " : "") << "(" << format_number(s.x[i]) << ", " << format_number(s.y[i]) << ")";
    }
    md << (s.x.size() > 12 ? ", ..." : "") << "]";
  }
  md << ".";
  if (!spec.label.empty()) md << " From " << spec.label << ".";
  md << "\n\n";
  summary.charts.emplace_back(section, spec);
}

void Page::views(const std::vector<ViewSpec>& list) {
  if (list.empty()) return;
  html << "<div class=\"gallery views\">\n";
  for (const auto& v : list) {
    json layers = json::array();
    for (const auto& l : v.layers) {
      json j = {{"positions", base64(l.positions.data(), l.positions.size() * sizeof(float))},
                {"colour", l.colour}, {"name", l.name}};
      if (!l.colours.empty()) j["colors"] = base64(l.colours.data(), l.colours.size());
      if (!l.faces.empty()) j["faces"] = base64(l.faces.data(), l.faces.size() * sizeof(std::uint32_t));
      layers.push_back(j);
    }
    const std::string id = new_id("view");
    data_block(id, {{"layers", layers}, {"up_z", v.z_up}});
    html << "<figure><canvas class=\"vc3d-view\" data-src=\"" << id << "\" data-key=\"" << escape_html(v.key) << "\""
         << (v.group.empty() ? "" : " data-group=\"" + escape_html(v.group) + "\"")
         << " title=\"drag to rotate, scroll to zoom\"></canvas><figcaption>" << escape_html(v.caption);
    if (v.layers.size() > 1) {
      html << "<br>";
      for (const auto& l : v.layers) {
        html << "<span class=\"swatch\" style=\"background:" << escape_html(l.colour) << "\"></span>"
             << escape_html(l.name) << " ";
      }
    }
    html << "</figcaption></figure>\n";
    md << "- 3D view (in index.html): " << v.caption << "\n";
    summary.view_keys.push_back(v.key);
    ++summary.views;
  }
  html << "</div>\n";
  md << "\n";
}

void Page::label(const std::string& text) {
  html << label_html(text) << "\n";
  md << "_From " << text << "_\n\n";
}

void Page::details(const std::string& summary_text, const std::string& body) {
  html << "<details><summary>" << escape_html(summary_text) << "</summary><pre>" << escape_html(body)
       << "</pre></details>\n";
}

}  // namespace vc3d::report
