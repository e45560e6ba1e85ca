#include "report_builder.h"

#include <algorithm>
#include <map>
#include <stdexcept>

#include "problems.h"
#include "report_page.h"
#include "vc3d/common/atomic_file.h"

namespace vc3d::report {
namespace fs = std::filesystem;

namespace {

bool is_image(const fs::path& p) {
  const std::string e = lower(p.extension().string());
  return e == ".png" || e == ".gif" || e == ".jpg" || e == ".jpeg";
}

// Inlined JavaScript: only a literal "</script" would end the element early.
std::string js_safe(std::string s) {
  for (std::size_t p = 0; (p = s.find("</script", p)) != std::string::npos; p += 9) s.replace(p, 8, "<\\/script");
  return s;
}

std::string read_web_asset(const fs::path& dir, const std::string& name) {
  const fs::path path = dir / name;
  if (!fs::exists(path)) {
    throw std::invalid_argument("report web asset '" + path.string() +
                                "' is missing (build the vc3d_report_web target, which runs npm ci)");
  }
  return read_file(path);
}

// Per section and slot, the run that is shown: a full run beats a quick one, and among equals
// the one found later (a later --runs folder) wins.
std::map<Section, Runs> select_runs(const std::vector<Run>& runs) {
  std::map<std::pair<Section, std::string>, const Run*> chosen;
  for (const auto& run : runs) {
    if (run.tool == "vc3d-report") continue;  // an earlier report among the run folders
    const auto key = std::make_pair(run.section, slot_of(run));
    auto it = chosen.find(key);
    if (it == chosen.end() || !(is_quick(run) && !is_quick(*it->second))) chosen[key] = &run;
  }
  std::map<Section, Runs> by_section;
  for (const auto& [key, run] : chosen) by_section[key.first].push_back(run);
  for (auto& [section, list] : by_section) {
    std::sort(list.begin(), list.end(), [](const Run* a, const Run* b) { return a->order < b->order; });
  }
  return by_section;
}

void other_runs(Page& page, const Runs& runs) {
  for (const Run* run : runs) {
    page.heading(3, "", run->dir.filename().string());
    page.markdown("Run of `" + (run->tool.empty() ? std::string("an unknown tool") : run->tool) + "`: " + run_label(*run));
    std::vector<Figure> figures;
    for (const auto& image : run->images) {
      if (figures.size() >= 8) break;
      figures.push_back({image, fs::relative(image, run->dir).generic_string(), {}, {}});
    }
    page.figures(figures, run_id(*run));
    run_details(page, *run);
  }
}

}  // namespace

Section section_of_tool(const std::string& tool) {
  if (tool == "vc3d-render" || tool == "vc3d-nerf" || tool == "vc3d-bench-render" || tool == "vc3d-bench-nerf") {
    return Section::kProblem1;
  }
  if (tool == "vc3d-points" || tool == "vc3d-cubes" || tool == "vc3d-bench-points") return Section::kProblem2;
  if (tool == "vc3d-reconstruct" || tool == "vc3d-surface-experiment" || tool == "vc3d-bench-surface" ||
      tool == "scan_scale_bench.py") {
    return Section::kProblem3;
  }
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
        run.tool = fs::path(run.command.substr(0, run.command.find(' '))).filename().string();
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
        run.order = static_cast<int>(runs.size());
        runs.push_back(std::move(run));
      }
    }
  }
  return runs;
}

ReportSummary build_report(const ReportOptions& options) {
  if (options.runs.empty()) throw std::invalid_argument("build_report: no run folders given");
  if (options.output_dir.empty()) throw std::invalid_argument("build_report: no output folder given");
  if (options.max_points < 1 || options.max_faces < 1 || options.max_total_faces < 1) {
    throw std::invalid_argument("build_report: max_points, max_faces and max_total_faces must be >= 1");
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
  page.summary.runs = static_cast<int>(runs.size());
  auto by_section = select_runs(runs);

  page.html << "<nav><a href=\"#p1\">Problem 1: volume rendering</a><a href=\"#p2\">Problem 2: single image to 3D</a>"
               "<a href=\"#p3\">Problem 3: surface reconstruction</a>"
            << (by_section.count(Section::kOther) ? "<a href=\"#other\">Other runs</a>" : "") << "</nav>\n<main>\n";
  struct Part {
    Section section;
    const char* anchor;
    const char* title;
    void (*write)(Page&, const Runs&);
  };
  const Part parts[] = {{Section::kProblem1, "p1", "Problem 1: volume rendering", problem1},
                        {Section::kProblem2, "p2", "Problem 2: single image to 3D", problem2},
                        {Section::kProblem3, "p3", "Problem 3: surface reconstruction", problem3},
                        {Section::kOther, "other", "Other runs", other_runs}};
  for (const auto& part : parts) {
    const auto it = by_section.find(part.section);
    if (part.section == Section::kOther && it == by_section.end()) continue;
    page.section = part.section;
    page.html << "<section id=\"" << part.anchor << "\">\n";
    page.heading(2, "", part.title);
    part.write(page, it == by_section.end() ? Runs{} : it->second);
    page.html << "</section>\n";
  }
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
