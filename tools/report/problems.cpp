#include "problems.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include <ATen/ATen.h>
#include <torch/types.h>

#include "theory.h"
#include "vc3d/rendering/image_io.h"
#include "vc3d/rendering/image_metrics.h"

namespace vc3d::report {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// ---------------------------------------------------------------- shared

std::string num(const std::optional<double>& v, int digits = 4) {
  if (!v) return "-";
  const double a = std::abs(*v);
  if (*v == std::floor(*v) && a < 1e9) return std::to_string(static_cast<long long>(*v));
  if (a != 0 && (a < 1e-3 || a >= 1e5)) {
    std::ostringstream s;
    s.precision(3);
    s << std::scientific << *v;
    return s.str();
  }
  return fixed(*v, a >= 100 ? 1 : digits);
}

std::string num(double v, int digits = 4) { return num(std::optional<double>(v), digits); }

// The first of the run's JSON files holding `key` at its top level.
json json_with_key(const Run& run, const std::string& key) {
  for (const auto& f : run.jsons) {
    json j = read_json(f);
    if (j.is_object() && j.contains(key)) return j;
  }
  return nullptr;
}

const Run* first_of(const Runs& runs, const std::string& tool) {
  for (const Run* r : runs) {
    if (r->tool == tool) return r;
  }
  return nullptr;
}

// Mean PSNR of a picture against the course's picture of the same name. PNGs: the larger of the
// two is area-averaged to the smaller's size. GIFs: frame i of n is compared with frame i * m / n
// of the reference's m frames (the same orbit pose) when one count divides the other.
std::optional<double> picture_psnr(const fs::path& mine, const fs::path& reference, int* frames, std::string* size) {
  try {
    std::vector<torch::Tensor> a, b;
    if (lower(mine.extension().string()) == ".gif") {
      a = rendering::read_gif(mine);
      b = rendering::read_gif(reference);
    } else {
      a = {rendering::read_image(mine)};
      b = {rendering::read_image(reference)};
    }
    if (a.empty() || b.empty()) return std::nullopt;
    std::vector<std::pair<std::size_t, std::size_t>> pairs;
    if (b.size() % a.size() == 0) {
      for (std::size_t i = 0; i < a.size(); ++i) pairs.emplace_back(i, i * (b.size() / a.size()));
    } else if (a.size() % b.size() == 0) {
      for (std::size_t j = 0; j < b.size(); ++j) pairs.emplace_back(j * (a.size() / b.size()), j);
    } else {
      return std::nullopt;
    }
    auto rgb = [](torch::Tensor t) {
      if (t.dim() == 2) t = t.unsqueeze(2);
      if (t.size(2) == 1) t = t.expand({t.size(0), t.size(1), 3});
      return t.narrow(2, 0, 3).to(torch::kFloat);
    };
    double sum = 0;
    for (const auto& [i, j] : pairs) {
      torch::Tensor x = rgb(a[i]), y = rgb(b[j]);
      const std::int64_t h = std::min(x.size(0), y.size(0)), w = std::min(x.size(1), y.size(1));
      auto fit = [&](const torch::Tensor& t) {
        if (t.size(0) == h && t.size(1) == w) return t.contiguous();
        return at::adaptive_avg_pool2d(t.permute({2, 0, 1}).unsqueeze(0), {h, w}).squeeze(0).permute({1, 2, 0}).contiguous();
      };
      sum += rendering::psnr(fit(x), fit(y));
      if (size) *size = std::to_string(a[i].size(1)) + "x" + std::to_string(a[i].size(0));
    }
    if (frames) *frames = static_cast<int>(pairs.size());
    return sum / pairs.size();
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

int gif_frames(const fs::path& gif) {
  try {
    return static_cast<int>(rendering::read_gif(gif).size());
  } catch (const std::exception&) {
    return 0;
  }
}

fs::path reference_picture(const Page& page, const std::string& name) {
  if (page.options.reference_dir.empty()) return {};
  const fs::path p = page.options.reference_dir / name;
  return fs::exists(p) ? p : fs::path();
}

// The `block:` section of a YAML file as text (top-level key and its indented lines).
std::string yaml_block(const fs::path& file, const std::string& block) {
  if (!fs::exists(file)) return "";
  std::istringstream in(read_file(file));
  std::string line, out;
  bool inside = false;
  while (std::getline(in, line)) {
    if (!line.empty() && !std::isspace(static_cast<unsigned char>(line[0]))) inside = line.rfind(block + ":", 0) == 0;
    if (inside) out += line + "\n";
  }
  return out;
}

// The labels of the runs behind a table or chart, joined.
std::string joined_labels(const std::set<const Run*>& runs) {
  std::string out;
  for (const Run* r : runs) out += (out.empty() ? "" : "; ") + run_label(*r);
  return out;
}

// A tool's Markdown file placed under a question: its headings become h4 and below.
std::string demoted(const std::string& text) {
  std::istringstream in(text);
  std::string line, out;
  while (std::getline(in, line)) out += (line.rfind('#', 0) == 0 ? "###" : "") + line + "\n";
  return out;
}

void all_details(Page& page, const Runs& runs) {
  if (runs.empty()) return;
  page.html << "<div class=\"raw\">\n";
  for (const Run* r : runs) run_details(page, *r);
  page.html << "</div>\n";
}

// ---------------------------------------------------------------- Problem 1

const char* picture_caption(const std::string& name) {
  static const std::map<std::string, const char*> captions = {
      {"grid_vis.png", "pixel grid of camera 0 in NDC: red = x, green = y, (xy + 1) / 2"},
      {"ray_vis.png", "|ray direction| of camera 0 in world space, as RGB"},
      {"point_vis.png", "the stratified sample points along camera 0's rays"},
      {"depth_vis.png", "rendered depth of view 0 (near = dark)"},
      {"render_cube.gif", "orbit rendered by the volume renderer"},
      {"render_nerf.gif", "orbit of the lego NeRF"},
      {"render_nerf_frame0.png", "first frame of the lego orbit"},
      {"test_grid.png", "test views: ground truth (top) against the NeRF's render (bottom)"}};
  const auto it = captions.find(name);
  return it == captions.end() ? "" : it->second;
}

Figure picture(const Page& page, const Run& run, const std::string& name, const std::string& extra,
               std::vector<std::vector<std::string>>* compare_rows) {
  Figure f;
  f.path = run_file(run, name);
  if (f.path.empty()) return f;
  f.caption = std::string(picture_caption(name)) + extra;
  if (name.find(".gif") != std::string::npos) {
    f.caption += " (" + std::to_string(gif_frames(f.path)) + " frames)";
  }
  f.caption += ", " + run.dir.filename().string();
  f.reference = reference_picture(page, name);
  if (!f.reference.empty()) {
    int frames = 1;
    std::string size;
    f.psnr_db = picture_psnr(f.path, f.reference, &frames, &size);
    if (compare_rows) {
      compare_rows->push_back({name, run.dir.filename().string(), size.empty() ? "-" : size,
                               f.psnr_db ? std::to_string(frames) : "0 (frame counts do not match)", num(f.psnr_db, 2)});
    }
  }
  return f;
}

bool is_fit(const Run& run) {
  const json scene = read_json(run.dir / "scene.json");
  return scene.is_object() && scene.contains("final_loss");
}

void box_fit(Page& page, const Run& fit) {
  const json scene = read_json(fit.dir / "scene.json");
  // The course's fitted box (framework-facts.md, from public reports).
  const std::vector<double> centre = {0.25, 0.25, 0.0}, sides = {2.0, 1.5, 1.5};
  TableSpec t;
  t.title = "Box fit: fitted parameters against the course's result";
  t.columns = {"parameter", "fitted", "course's fit", "largest |difference|"};
  for (const auto& [key, value] : scene.items()) {
    if (!value.is_array()) continue;
    const std::vector<double>* truth = lower(key).find("center") != std::string::npos ? &centre
                                       : lower(key).find("side") != std::string::npos ? &sides : nullptr;
    std::string fitted, expected = "-";
    double worst = 0;
    for (std::size_t i = 0; i < value.size(); ++i) {
      const double v = value[i].is_number() ? value[i].get<double>() : NAN;
      fitted += (i ? ", " : "") + fixed(v, 3);
      if (truth && i < truth->size()) worst = std::max(worst, std::abs(v - (*truth)[i]));
    }
    if (truth) {
      expected.clear();
      for (std::size_t i = 0; i < truth->size(); ++i) expected += (i ? ", " : "") + fixed((*truth)[i], 2);
    }
    t.rows.push_back({key, "(" + fitted + ")", truth ? "(" + expected + ")" : "-", truth ? fixed(worst, 4) : "-"});
  }
  if (auto loss = number_at(scene, "final_loss")) t.rows.push_back({"final loss (MSE)", num(*loss), "-", "-"});
  t.label = run_label(fit, scene);
  page.table(t);
  std::vector<Figure> figures;
  if (auto gif = run_file(fit, "render_cube.gif"); !gif.empty()) {
    figures.push_back({gif, "orbit of the fitted box (" + std::to_string(gif_frames(gif)) + " frames)", {}, {}});
  }
  page.figures(figures, run_id(fit));
}

void nerf_part(Page& page, const Runs& runs, std::vector<std::vector<std::string>>& compare_rows) {
  std::vector<const Run*> renders, trains, evals;
  const Run* bench = nullptr;
  for (const Run* r : runs) {
    if (r->tool == "vc3d-bench-nerf") bench = r;
    if (r->tool != "vc3d-nerf") continue;
    const std::string sub = subcommand(*r);
    if (sub == "render") renders.push_back(r);
    if (sub == "train") trains.push_back(r);
    if (sub == "evaluate") evals.push_back(r);
  }
  page.heading(3, "p1-nerf", "Rendering the lego NeRF");
  if (renders.empty()) {
    page.missing("the lego NeRF's orbit GIF",
                 "build/bin/vc3d-nerf render --config configs/nerf_lego_fast.yaml --output-dir outputs/nerf");
  }
  for (const Run* r : renders) {
    std::vector<Figure> figures;
    Figure gif = picture(page, *r, "render_nerf.gif", " (" + config_name(*r) + ")", &compare_rows);
    if (!gif.path.empty()) figures.push_back(gif);
    page.figures(figures, run_id(*r));
    page.label(run_label(*r));
  }

  // Recipes: training (train_log.json) and evaluation (metrics.json) per config.
  struct Recipe {
    std::string field, steps = "-", train_time = "-", val_psnr = "-", views = "-", psnr = "-", ssim = "-", rays = "-";
    std::vector<double> t, v;  // validation PSNR against training time
  };
  std::map<std::string, Recipe> recipes;
  std::vector<std::string> labels;
  for (const Run* r : trains) {
    if (config_name(*r).rfind("nerf_lego", 0) != 0) continue;  // captures: capture_part
    Recipe& rec = recipes[config_name(*r)];
    const json log = read_json(r->dir / "train_log.json");
    if (!log.is_array()) continue;
    for (const auto& e : log) {
      if (e.contains("val_psnr") && e.contains("elapsed_s")) {
        rec.t.push_back(e["elapsed_s"].get<double>());
        rec.v.push_back(e["val_psnr"].get<double>());
      }
      if (e.contains("summary")) {
        const auto& s = e["summary"];
        rec.field = s.value("field", rec.field);
        rec.steps = num(number_at(s, "steps"));
        rec.train_time = num(number_at(s, "elapsed_s"), 1);
        rec.val_psnr = num(number_at(s, "final_val_psnr"), 2);
        if (auto t = number_at(s, "elapsed_s"); t && number_at(s, "final_val_psnr")) {
          rec.t.push_back(*t);
          rec.v.push_back(*number_at(s, "final_val_psnr"));
        }
      }
    }
    labels.push_back(run_label(*r));
  }
  for (const Run* r : evals) {
    if (config_name(*r).rfind("nerf_lego", 0) != 0) continue;  // captures: capture_part
    Recipe& rec = recipes[config_name(*r)];
    const json m = read_json(r->dir / "metrics.json");
    if (!m.is_object()) continue;
    rec.field = m.value("field", rec.field);
    if (rec.steps == "-") rec.steps = num(number_at(m, "weights_steps"));
    rec.views = num(number_at(m, "n_views"));
    rec.psnr = num(number_at(m, "psnr_mean"), 2);
    rec.ssim = num(number_at(m, "ssim_mean"), 3);
    rec.rays = num(std::round(number_at(m, "render_rays_per_second").value_or(NAN)));
    labels.push_back(run_label(*r, m));
  }
  page.heading(3, "p1-nerf-recipes", "NeRF recipes: quality against training time");
  if (recipes.empty()) {
    page.missing("a NeRF training or evaluation",
                 "build/bin/vc3d-nerf evaluate --config configs/nerf_lego_fast.yaml --data ../shared/data/lego_400 "
                 "--output-dir outputs/nerf-evaluate");
  } else {
    TableSpec t;
    t.id = "p1-nerf-table";
    t.title = "NeRF recipes: PSNR / SSIM on the lego test views and training time";
    t.columns = {"recipe", "field", "steps", "training time (s)", "validation PSNR (dB)", "test views",
                 "test PSNR (dB)", "test SSIM", "render rays/s"};
    for (const auto& [name, r] : recipes) {
      t.rows.push_back({name, r.field.substr(0, r.field.find('(')), r.steps, r.train_time, r.val_psnr, r.views, r.psnr, r.ssim, r.rays});
      t.row_keys.push_back(name);
    }
    for (std::size_t i = 0; i < labels.size(); ++i) t.label += (i ? "; " : "") + labels[i];
    page.table(t);
  }
  for (const Run* r : evals) {
    if (auto grid = run_file(*r, "test_grid.png"); !grid.empty()) {
      page.figures({{grid, std::string(picture_caption("test_grid.png")) + ", " + config_name(*r), {}, {}}}, run_id(*r));
    }
  }
  ChartSpec c;
  c.title = "NeRF: test PSNR against training time, per recipe";
  c.capability = "nerf";
  c.x = {"training time", "s"};
  c.y = {"PSNR on held-out views", "dB"};
  std::vector<double> xs;
  for (const auto& [name, r] : recipes) {
    if (r.t.empty()) continue;
    c.series.push_back({name + " (validation views during training)", r.t, r.v, {}});
    xs.insert(xs.end(), r.t.begin(), r.t.end());
  }
  for (const auto& l : labels) c.label += (c.label.empty() ? "" : "; ") + l;
  if (bench) {
    const json b = json_with_key(*bench, "training");
    if (b.contains("psnr_against_time") && b["psnr_against_time"].is_array()) {
      Series s{"nerf_lego_fast (checkpoints, test views)", {}, {}, {}};
      for (const auto& e : b["psnr_against_time"]) {
        s.x.push_back(e.value("train_seconds", NAN));
        s.y.push_back(e.value("test_psnr", NAN));
        s.labels.push_back(e.value("checkpoint", ""));
      }
      xs.insert(xs.end(), s.x.begin(), s.x.end());
      c.series.push_back(s);
      c.label += (c.label.empty() ? "" : "; ") + run_label(*bench, b);
    }
  }
  c.x.log = spans_decades(xs);
  c.source = "train_log.json, vc3d-bench-nerf";
  if (!c.series.empty()) page.chart(c);
  else page.missing("a NeRF PSNR-against-training-time curve",
                    "build/bin/vc3d-nerf train --config configs/nerf_lego_fast.yaml --data ../shared/data/lego_400 "
                    "--output-dir outputs/nerf-train");
  if (bench) {
    const json b = json_with_key(*bench, "rendering");
    if (b.is_object() && b["rendering"].is_object()) {
      TableSpec t;
      t.title = "NeRF rendering speed on the test views";
      t.columns = {"field and sampler", "rays/s", "samples per ray", "PSNR (dB)"};
      for (const auto& [k, v] : b["rendering"].items()) {
        if (!v.is_object()) continue;
        t.rows.push_back({k, num(number_at(v, "rays_per_second"), 0), num(number_at(v, "samples_per_ray"), 1),
                          num(number_at(v, "psnr"), 2)});
      }
      t.label = run_label(*bench, b);
      page.table(t);
    }
    const json k = json_with_key(*bench, "field_kernel");
    if (k.is_object() && k["field_kernel"].is_object() && k["field_kernel"]["by_threads"].is_array()) {
      TableSpec t;
      t.title = "NeRF grid field on the CPU: fused kernel against the op graph";
      t.columns = {"threads", "fused fwd+bwd samples/s", "op graph fwd+bwd samples/s", "fused / op graph",
                   "fused share of the matmul peak"};
      for (const auto& row : k["field_kernel"]["by_threads"]) {
        t.rows.push_back({num(number_at(row, "threads"), 0),
                          num(number_at(row, "fused/forward_backward_samples_per_second"), 0),
                          num(number_at(row, "ops/forward_backward_samples_per_second"), 0),
                          num(number_at(row, "fused_over_ops_forward_backward"), 2),
                          num(number_at(row, "fused/forward_backward_fraction_of_matmul_peak"), 3)});
      }
      t.label = run_label(*bench, k);
      page.table(t);
    }
  }
}

// The value of `flag` in a run's command ("--data DIR" or "--data=DIR"), or "".
std::string flag_value(const Run& run, const std::string& flag) {
  std::stringstream s(run.command);
  std::string word;
  while (s >> word) {
    if (word == flag && (s >> word)) return word;
    if (word.rfind(flag + "=", 0) == 0) return word.substr(flag.size() + 1);
  }
  return "";
}

// Real captures (evaluations with a recipe other than the lego's): test PSNR / SSIM against
// training time per capture, from each evaluation's metrics.json and the training log of the run
// its checkpoint came from (the folder holding it), with the test views beside the photographs.
void capture_part(Page& page, const Runs& runs) {
  struct Point {
    double minutes = NAN, psnr = NAN;
    std::vector<std::string> row;
    const Run* run = nullptr;
  };
  std::map<std::string, std::vector<Point>> captures;
  std::map<std::string, const Run*> trains;  // by run folder name
  for (const Run* r : runs)
    if (r->tool == "vc3d-nerf" && subcommand(*r) == "train") trains[r->dir.filename().string()] = r;
  for (const Run* r : runs) {
    if (r->tool != "vc3d-nerf" || subcommand(*r) != "evaluate" || config_name(*r).rfind("nerf_lego", 0) == 0) continue;
    const json m = read_json(r->dir / "metrics.json");
    if (!m.is_object()) continue;
    const fs::path weights = m.value("weights", std::string());
    const auto steps = number_at(m, "weights_steps");
    Point p;
    p.run = r;
    p.psnr = number_at(m, "psnr_mean").value_or(NAN);
    if (const auto t = trains.find(weights.parent_path().filename().string()); t != trains.end() && steps) {
      const json log = read_json(t->second->dir / "train_log.json");
      double best = -1;
      if (log.is_array())
        for (const auto& e : log) {
          const auto s = number_at(e, "step"), el = number_at(e, "elapsed_s");
          if (s && el && *s <= *steps && *s > best) {
            best = *s;
            p.minutes = *el / 60;
          }
        }
    }
    std::string size = "-";
    if (m.contains("image_size") && m["image_size"].is_array() && m["image_size"].size() == 2)
      size = num(m["image_size"][0].get<double>()) + "x" + num(m["image_size"][1].get<double>());
    const std::string capture = fs::path(flag_value(*r, "--data")).filename().string();
    // One series per training run: its folder and the checkpoint's file name.
    const std::string training = weights.parent_path().filename().string();
    p.row = {capture, size, (weights.parent_path().filename() / weights.filename()).string(), num(steps), num(std::isnan(p.minutes) ? std::nullopt : std::optional<double>(p.minutes), 1),
             num(number_at(m, "psnr_mean"), 2), num(number_at(m, "ssim_mean"), 3),
             num(number_at(m, "appearance/psnr_right_half_fit_left"), 2),
             m.contains("appearance") && m["appearance"].is_object() ? m["appearance"].value("model", "-") : "-"};
    captures[capture + " " + size + (training.empty() ? "" : " (" + training + ")")].push_back(p);
  }
  if (captures.empty()) return;
  page.heading(3, "p1-nerf-captures", "NeRF on captures: test PSNR against training time");
  TableSpec t;
  t.id = "p1-nerf-captures-table";
  t.title = "Captures: test views (held out) against training time, per checkpoint";
  t.columns = {"capture", "image size", "checkpoint", "steps", "training time (min)", "test PSNR (dB)", "test SSIM",
               "right halves, map fitted on the left (dB)", "appearance"};
  ChartSpec c;
  c.title = "Captures: test PSNR against training time";
  c.capability = "nerf";
  c.x = {"training time", "min"};
  c.y = {"PSNR on held-out views", "dB"};
  std::set<const Run*> used;
  for (auto& [name, points] : captures) {
    std::sort(points.begin(), points.end(), [](const Point& a, const Point& b) { return a.minutes < b.minutes; });
    Series series{name, {}, {}, {}};
    for (const auto& p : points) {
      t.rows.push_back(p.row);
      t.row_keys.push_back(name + " " + p.row[2]);
      used.insert(p.run);
      if (!std::isnan(p.minutes) && !std::isnan(p.psnr)) {
        series.x.push_back(p.minutes);
        series.y.push_back(p.psnr);
        series.labels.push_back(p.row[2]);
      }
    }
    if (!series.x.empty()) c.series.push_back(series);
  }
  t.label = joined_labels(used);
  page.table(t);
  c.label = t.label;
  c.source = "metrics.json of vc3d-nerf evaluate, train_log.json of the checkpoint's training";
  if (!c.series.empty()) page.chart(c);
}

void render_speed(Page& page, const Run* bench) {
  page.heading(3, "p1-speed", "Speed against error: volume rendering");
  if (!bench) {
    page.missing("the rendering benchmark", "build/bin/vc3d-bench-render > outputs/bench-render/result.json");
    return;
  }
  const json b = json_with_key(*bench, "speed_vs_error");
  if (!b.is_object()) return;
  double pixels = 256.0 * 256.0;
  if (b.contains("image_size") && b["image_size"].is_array() && b["image_size"].size() == 2) {
    pixels = b["image_size"][0].get<double>() * b["image_size"][1].get<double>();
  }
  std::map<std::string, Series> psnr, speed;
  std::vector<double> xs, ys;
  for (const auto& e : b["speed_vs_error"]) {
    const std::string field = e.value("field", "?");
    const double s = e.value("samples_per_ray", NAN), t = e.value("seconds", NAN);
    psnr[field].name = field;
    psnr[field].x.push_back(s);
    psnr[field].y.push_back(e.value("psnr_color_dB", NAN));
    speed[field].name = field + " (chunks of 4096 rays)";
    speed[field].x.push_back(s);
    speed[field].y.push_back(pixels / t);
    xs.push_back(s);
    ys.push_back(pixels / t);
  }
  if (b.contains("speed") && b["speed"].is_array() && !b["speed"].empty()) {
    std::map<double, double> best;
    for (const auto& e : b["speed"]) {
      const double s = e.value("samples_per_ray", NAN);
      best[s] = std::max(best[s], e.value("rays_per_s", 0.0));
    }
    Series s{"box, best chunk size", {}, {}, {}};
    for (const auto& [k, v] : best) {
      s.x.push_back(k);
      s.y.push_back(v);
      ys.push_back(v);
    }
    speed["~best"] = s;
  }
  const std::string label = run_label(*bench, b);
  ChartSpec c1;
  c1.title = "Rendering: PSNR against samples per ray (reference: " +
             format_number(b["speed_vs_error"].empty() ? 0 : b["speed_vs_error"][0].value("reference_samples", 0.0)) +
             " samples)";
  c1.capability = "rendering";
  c1.x = {"samples per ray", "1", spans_decades(xs)};
  c1.y = {"colour PSNR against the reference", "dB"};
  for (auto& [k, s] : psnr) c1.series.push_back(s);
  c1.label = label;
  c1.source = "vc3d-bench-render speed_vs_error";
  page.chart(c1);
  ChartSpec c2;
  c2.title = "Rendering: speed against samples per ray";
  c2.capability = "rendering";
  c2.x = {"samples per ray", "1", spans_decades(xs)};
  c2.y = {"speed", "rays/s", spans_decades(ys)};
  for (auto& [k, s] : speed) c2.series.push_back(s);
  c2.label = label;
  c2.source = "vc3d-bench-render speed_vs_error and speed";
  page.chart(c2);
  if (b.contains("compute_weights") && b["compute_weights"].contains("variants")) {
    TableSpec t;
    t.title = "Compositing weights of " + format_number(b["compute_weights"].value("rays", 0.0)) + " rays x " +
              format_number(b["compute_weights"].value("samples", 0.0)) + " samples";
    t.columns = {"implementation", "forward (s)", "forward + backward (s)", "max |difference| to double"};
    for (const auto& v : b["compute_weights"]["variants"]) {
      t.rows.push_back({v.value("name", "?"), num(number_at(v, "forward_seconds")),
                        num(number_at(v, "forward_backward_seconds")), num(number_at(v, "max_abs_diff_vs_double"))});
    }
    t.label = label;
    page.table(t);
  }
}

// ---------------------------------------------------------------- Problem 2

struct Model {
  std::string name, variant, loss;
  fs::path dir;
  json metrics, history;
  std::optional<double> seconds;
  const Run* run = nullptr;
};

double mean_grad_fraction(const json& history) {
  double s = 0;
  int n = 0;
  for (const auto& e : history) {
    if (e.contains("grad_fraction")) {
      s += e["grad_fraction"].get<double>();
      ++n;
    }
  }
  return n ? s / n : NAN;
}

std::vector<ViewSpec> prediction_views(const Model& m, int count, const Page& page) {
  std::vector<ViewSpec> views;
  const fs::path dir = m.dir / "predictions";
  if (!fs::is_directory(dir)) return views;
  std::vector<fs::path> preds;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.size() > 9 && n.substr(n.size() - 9) == "_pred.ply") preds.push_back(e.path());
  }
  std::sort(preds.begin(), preds.end());
  for (const auto& p : preds) {
    if (static_cast<int>(views.size()) >= count) break;
    const std::string stem = p.filename().string().substr(0, p.filename().string().size() - 9);
    const fs::path gt = dir / (stem + "_gt.ply");
    auto pred_layer = ply_layer(p, page.options.max_points, page.options.max_faces, nullptr);
    auto gt_layer = ply_layer(gt, page.options.max_points, page.options.max_faces, nullptr);
    if (!pred_layer || !gt_layer) continue;
    gt_layer->colour = "#4aa8f0";  // the colours of predictions.png
    gt_layer->colours.clear();
    gt_layer->name = "ground truth";
    pred_layer->colour = "#f0921e";
    pred_layer->colours.clear();
    pred_layer->name = "prediction";
    const auto u = stem.find('_');
    ViewSpec v;
    v.key = m.name + ":" + stem;
    v.caption = m.name + ": held-out cube " + stem.substr(0, u) + ", view " + (u == std::string::npos ? "" : stem.substr(u + 1));
    v.group = "p2-" + stem;
    v.layers = {*gt_layer, *pred_layer};
    views.push_back(v);
  }
  return views;
}

void points_speed(Page& page, const Run* bench) {
  if (!bench) {
    page.missing("the point-set distance benchmark", "build/bin/vc3d-bench-points --quick > outputs/bench-points/result.json");
    return;
  }
  const json b = json_with_key(*bench, "cases");
  if (!b.is_object()) return;
  struct Peer {
    const char* name;
    const char* path;
  };
  // fwd+bwd: forward and backward; fwd: forward only (what the peer offers).
  const Peer peers[] = {{"vc3d CD fwd+bwd", "chamfer/vc3d_auto/seconds"},
                        {"vc3d HD fwd+bwd", "hausdorff/vc3d_auto/seconds"},
                        {"cdist CD fwd+bwd", "chamfer/torch_cdist/seconds"},
                        {"Open3D CD fwd", "open3d_forward_only/seconds"},
                        {"kd-tree query fwd", "bare_kd_tree_query/seconds"}};
  ChartSpec c;
  c.title = "Point-set distances: time against points (fwd+bwd: with gradient)";
  c.capability = "points";
  c.x = {"points per side (B clouds x N)", "points", true};
  c.y = {"time", "s", true};
  TableSpec t;
  t.title = "Point-set distances: time and relative error against a double-precision reference";
  t.columns = {"B x N", "vc3d CD (s)", "vc3d CD rel. error", "vc3d HD (s)", "torch::cdist CD (s)", "Open3D CD (s)",
               "bare kd-tree (s)"};
  for (const auto& p : peers) {
    Series s{p.name, {}, {}, {}};
    for (const auto& e : b["cases"]) {
      auto sec = number_at(e, p.path);
      if (!sec) continue;
      s.x.push_back(e.value("B", 1.0) * e.value("N", 0.0));
      s.y.push_back(*sec);
    }
    c.series.push_back(s);
  }
  for (const auto& e : b["cases"]) {
    t.rows.push_back({format_number(e.value("B", 1.0)) + " x " + format_number(e.value("N", 0.0)),
                      num(number_at(e, "chamfer/vc3d_auto/seconds")),
                      num(number_at(e, "chamfer/vc3d_auto/rel_error_vs_reference")),
                      num(number_at(e, "hausdorff/vc3d_auto/seconds")), num(number_at(e, "chamfer/torch_cdist/seconds")),
                      num(number_at(e, "open3d_forward_only/seconds")), num(number_at(e, "bare_kd_tree_query/seconds"))});
  }
  c.label = t.label = run_label(*bench, b) + (b.contains("open3d") ? "; Open3D " + b["open3d"].dump() : "");
  c.source = "vc3d-bench-points cases";
  page.chart(c);
  page.table(t);
}

// ---------------------------------------------------------------- Problem 3

struct SurfaceRow {
  std::string setting, method;
  json metrics;
  fs::path dir;  // holds mesh.ply, mesh.png, constraints.*
  const Run* run = nullptr;
};

std::string setting_of(const json& m) {
  const std::string method = m.value("method", "?");
  if (method != "mls") return method;
  // Degree 1 with the sphere term (5 basis terms) is named apart from the plane.
  const std::string sphere = m.value("basis_terms", 0.0) == 5 ? "-sphere" : "";
  return "mls-d" + format_number(m.value("degree", 0.0)) + sphere;
}

int group_of(const std::string& method, const json& m) {
  return method == "mls" ? static_cast<int>(m.value("degree", 0.0)) : 3;
}

}  // namespace

// ---------------------------------------------------------------- slots

std::string slot_of(const Run& run) {
  if (run.tool == "vc3d-render") return "render:" + (config_name(run).empty() ? run.dir.filename().string() : config_name(run));
  if (run.tool == "vc3d-nerf") {
    // The lego recipes: one run each; a capture's runs (its checkpoints, other captures) all stay.
    const std::string slot = "nerf-" + subcommand(run) + ":" + config_name(run);
    return config_name(run).rfind("nerf_lego", 0) == 0 ? slot : slot + ":" + run.dir.string();
  }
  if (run.tool.rfind("vc3d-bench", 0) == 0) return run.tool;
  if (run.tool == "vc3d-cubes" || run.tool == "vc3d-surface-experiment") return run.tool;
  if (run.tool == "vc3d-points") {
    if (subcommand(run) != "train") return "points-" + subcommand(run);
    const json m = read_json(run.dir / "metrics.json");
    return "points-train:" + (m.is_object() ? m.value("variant", "") + "_" + m.value("loss", "") : run.dir.filename().string());
  }
  if (run.tool == "vc3d-reconstruct") {
    const json m = read_json(run.dir / "metrics.json");
    return "reconstruct:" + (m.is_object() ? setting_of(m) : run.dir.filename().string());
  }
  return "other:" + run.dir.string();
}

// ---------------------------------------------------------------- Problem 1

void problem1(Page& page, const Runs& runs) {
  const Run* box = nullptr;
  std::vector<const Run*> others, fits;
  for (const Run* r : runs) {
    if (r->tool != "vc3d-render") continue;
    if (is_fit(*r)) fits.push_back(r);
    else if (!box && config_name(*r) == "box") box = r;
    else others.push_back(r);
  }
  if (!box && !others.empty()) {
    box = others.front();
    others.erase(others.begin());
  }
  std::vector<std::vector<std::string>> compare;
  std::vector<Figure> f11, f12, f14;
  if (box) {
    for (const char* n : {"grid_vis.png", "ray_vis.png"}) {
      if (auto f = picture(page, *box, n, "", &compare); !f.path.empty()) f11.push_back(f);
    }
    if (auto f = picture(page, *box, "point_vis.png", "", &compare); !f.path.empty()) f12.push_back(f);
    if (auto f = picture(page, *box, "render_cube.gif", "", &compare); !f.path.empty()) f14.push_back(f);
    if (auto f = picture(page, *box, "depth_vis.png", "", nullptr); !f.path.empty()) f14.push_back(f);
  }
  for (const Run* r : others) {
    if (auto f = picture(page, *r, "render_cube.gif", " (" + config_name(*r) + ")", nullptr); !f.path.empty()) {
      f.reference.clear();
      f14.push_back(f);
    }
  }
  // The NeRF part adds its GIF's row to the comparison; write it into a buffer first so that the
  // table can open the problem.
  Page nerf(page.options);
  nerf.section = page.section;
  nerf.next_id = 100000;
  Runs nerf_runs;
  for (const Run* r : runs) {
    if (r->tool == "vc3d-nerf" || r->tool == "vc3d-bench-nerf") nerf_runs.push_back(r);
  }
  nerf_part(nerf, nerf_runs, compare);
  capture_part(nerf, nerf_runs);

  TableSpec t;
  t.id = "p1-table";
  t.title = "Problem 1: pictures against the course's reference images (ta_images)";
  t.columns = {"picture", "run", "size", "frames compared", "PSNR (dB)"};
  t.rows = compare;
  if (box) t.label = run_label(*box);
  if (page.options.reference_dir.empty() || !fs::exists(page.options.reference_dir)) {
    page.missing("the course's reference images (ta_images) for comparison",
                 "vc3d-report --set reference_dir=../shared/data/reference/3dvc_hw2/ta_images");
  } else if (!compare.empty()) {
    page.table(t);
  }
  if (!box) {
    page.missing("the box renders of Problem 1.1-1.4",
                 "build/bin/vc3d-render --config configs/box.yaml --output-dir outputs/render/box");
  }
  page.heading(3, "p1-1", "1.1 Ray sampling: pixel grid and rays of camera 0");
  page.figures(f11, box ? run_id(*box) : "");
  page.heading(3, "p1-2", "1.2 Point sampling along the rays");
  page.figures(f12, box ? run_id(*box) : "");
  page.heading(3, "p1-3", "1.3 Transmittance through Figure 1's medium");
  page.markdown(transmittance_answer());
  page.heading(3, "p1-4", "1.4 Rendering: colour and depth");
  page.figures(f14, box ? run_id(*box) : "");
  if (box) page.label(run_label(*box));

  // The NeRF part, written into the buffer above.
  page.html << nerf.html.str();
  page.md << nerf.md.str();
  page.data << nerf.data.str();
  page.summary.images += nerf.summary.images;
  for (auto& c : nerf.summary.charts) page.summary.charts.push_back(c);
  for (auto& c : nerf.summary.tables) page.summary.tables.push_back(c);
  for (auto& m : nerf.summary.missing) page.summary.missing.push_back(m);

  page.heading(3, "p1-fit", "Fitting a box to the course's four views (train_box)");
  if (fits.empty()) {
    page.missing("a box fit", "build/bin/vc3d-render --config configs/train_box.yaml --output-dir outputs/render/train_box");
  }
  for (const Run* f : fits) box_fit(page, *f);
  const Run* bench = first_of(runs, "vc3d-bench-render");
  render_speed(page, bench);
  all_details(page, runs);
}

// ---------------------------------------------------------------- Problem 2

void problem2(Page& page, const Runs& runs) {
  const Run* experiment = nullptr;
  const Run* bench = first_of(runs, "vc3d-bench-points");
  std::vector<Model> models;
  json table;
  for (const Run* r : runs) {
    if (r->tool == "vc3d-points" && subcommand(*r) == "experiment") experiment = r;
  }
  std::set<std::string> names;
  if (experiment) {
    table = read_json(experiment->dir / "table.json");
    if (table.is_object() && table["rows"].is_array()) {
      for (const auto& row : table["rows"]) {
        if (row.value("loss", "") == "none") continue;
        Model m;
        m.name = row.value("model", "?");
        m.variant = row.value("variant", "");
        m.loss = row.value("loss", "");
        m.dir = experiment->dir / m.name;
        m.metrics = read_json(m.dir / "metrics.json");
        m.history = read_json(m.dir / "history.json");
        m.seconds = number_at(row, "seconds");
        m.run = experiment;
        names.insert(m.name);
        models.push_back(m);
      }
    }
  }
  for (const Run* r : runs) {
    if (r->tool != "vc3d-points" || subcommand(*r) != "train") continue;
    Model m;
    m.metrics = read_json(r->dir / "metrics.json");
    if (!m.metrics.is_object()) continue;
    m.variant = m.metrics.value("variant", "");
    m.loss = m.metrics.value("loss", "");
    m.name = m.variant + "_" + m.loss;
    if (names.count(m.name)) continue;
    m.dir = r->dir;
    m.history = read_json(r->dir / "history.json");
    m.seconds = number_at(m.metrics, "seconds");
    m.run = r;
    models.push_back(m);
  }

  page.heading(3, "p2-1a", "2.1(a) The Hausdorff distance is a metric");
  page.markdown(hausdorff_metric_answer());
  page.heading(3, "p2-1b", "2.1(b) Differentiable Chamfer and Hausdorff losses");
  page.markdown("Both are libtorch ops with their own backward in `vc3d::learning` (`chamfer_distance`, "
                "`hausdorff_distance`), with brute-force or kd-tree nearest neighbours; values and gradients are "
                "tested against brute-force references and finite differences (tests/learning). Their speed and "
                "error against peers:");
  points_speed(page, bench);

  page.heading(3, "p2-2a", "2.2(a) The network");
  const Run* config_run = experiment ? experiment : (models.empty() ? nullptr : models.front().run);
  if (config_run) {
    page.markdown("An image encoder (a CNN of four conv blocks to one feature vector) and a point decoder, "
                  "trained with Adam; the resolved model settings of `" + config_run->dir.filename().string() + "`:\n\n```\n" +
                  yaml_block(config_run->dir / "config.yaml", "model") + "```");
  }

  page.heading(3, "p2-2b", "2.2(b, c) Chamfer against Hausdorff training, on clean and noisy targets");
  if (models.empty()) {
    page.missing("a point-cloud training",
                 "build/bin/vc3d-cubes --output-dir outputs/cubes && build/bin/vc3d-points experiment --config "
                 "configs/points.yaml --data outputs/cubes --output-dir outputs/points-experiment");
  } else {
    TableSpec t;
    t.id = "p2-table";
    t.title = "Problem 2: the models and the mean-shape baseline on held-out cubes (against clean ground truth)";
    t.columns = {"model", "training targets", "training loss", "eval CD", "eval HD", "F-score",
                 "points with a gradient (mean over epochs)", "training time (s)"};
    for (const auto& m : models) {
      const json eval = m.metrics.is_object() ? m.metrics.value("eval", json::object()) : json::object();
      t.rows.push_back({m.name, m.variant, m.loss, num(number_at(eval, "chamfer")), num(number_at(eval, "hausdorff")),
                        num(number_at(eval, "fscore"), 3),
                        m.history.is_array() ? fixed(100 * mean_grad_fraction(m.history), 3) + "%" : "-",
                        num(m.seconds, 1)});
      t.row_keys.push_back(m.name);
    }
    if (table.is_object() && table["rows"].is_array()) {
      for (const auto& row : table["rows"]) {
        if (row.value("loss", "") != "none") continue;
        const json eval = row.value("eval", json::object());
        t.rows.push_back({row.value("model", "?"), row.value("variant", ""), "none (a fixed cloud)",
                          num(number_at(eval, "chamfer")), num(number_at(eval, "hausdorff")),
                          num(number_at(eval, "fscore"), 3), "-", "-"});
        t.row_keys.push_back(row.value("model", "?"));
      }
    } else {
      page.missing("the mean-shape baseline", "build/bin/vc3d-points experiment --config configs/points.yaml "
                                              "--data outputs/cubes --output-dir outputs/points-experiment");
    }
    std::set<const Run*> sources;
    for (const auto& m : models) sources.insert(m.run);
    for (const Run* r : sources) t.label += (t.label.empty() ? "" : "; ") + run_label(*r, table.is_object() ? table : json(nullptr));
    page.table(t);

    // Training curves: one chart per quantity, over epochs.
    struct Curve {
      const char* title;
      const char* path;
      const char* y;
      const char* unit;
      std::string loss;  // only models of this loss ("" = all)
      bool evaluated_only;
    };
    const Curve curves[] = {
        {"Training loss, Chamfer models: clean vs noisy", "train_loss",
         "squared Chamfer", "scene units^2", "chamfer", false},
        {"Training loss, Hausdorff models: clean vs noisy", "train_loss",
         "Hausdorff", "scene units", "hausdorff", false},
        {"Evaluation Chamfer: CD vs HD training", "eval/chamfer",
         "squared Chamfer to clean truth", "scene units^2", "", true},
        {"Evaluation Hausdorff: CD vs HD training", "eval/hausdorff",
         "Hausdorff to clean truth", "scene units", "", true},
        {"Points that receive a gradient", "grad_fraction", "fraction of points", "1", "",
         false}};
    for (const auto& cv : curves) {
      ChartSpec c;
      c.title = cv.title;
      c.x = {"epoch", "1"};
      c.y = {cv.y, cv.unit};
      std::vector<double> ys;
      for (const auto& m : models) {
        if (!cv.loss.empty() && m.loss != cv.loss) continue;
        if (!m.history.is_array()) continue;
        Series s{m.name, {}, {}, {}};
        for (const auto& e : m.history) {
          if (cv.evaluated_only && !e.value("evaluated", false)) continue;
          auto v = number_at(e, cv.path);
          if (!v) continue;
          s.x.push_back(e.value("epoch", 0.0));
          s.y.push_back(*v);
          ys.push_back(*v);
        }
        c.series.push_back(s);
      }
      c.y.log = spans_decades(ys);
      c.source = "history.json";
      std::set<const Run*> srcs;
      for (const auto& m : models) srcs.insert(m.run);
      c.label = joined_labels(srcs);
      page.chart(c);
    }
    std::vector<Figure> figures;
    for (const auto& m : models) {
      if (auto p = m.dir / "predictions.png"; fs::exists(p)) {
        figures.push_back({p, m.name + ": input image, ground truth (blue), prediction (orange) of held-out views", {}, {}});
      }
    }
    page.figures(figures, "p2-predictions");
    std::vector<ViewSpec> views;
    for (const auto& m : models) {
      auto v = prediction_views(m, 2, page);
      views.insert(views.end(), v.begin(), v.end());
    }
    if (!views.empty()) {
      page.markdown("Predicted (orange) against ground-truth (blue) clouds of held-out cubes; views of the same "
                    "cube turn together.");
    }
    page.views(views);
  }

  page.heading(3, "p2-2d", "2.2(d) Why is the Hausdorff loss less used in practice?");
  page.markdown(hausdorff_loss_reasoning());
  if (experiment) {
    if (auto a = run_file(*experiment, "analysis.md"); !a.empty()) page.markdown(demoted(read_file(a)));
  }
  all_details(page, runs);
}

// ---------------------------------------------------------------- Problem 3

namespace {

// The scan-scale benchmark (bench/surface/scan_scale_bench.py --result-dir DIR): wall time against
// Chamfer for every method on every input (clean, noisy), and the table of its rows.
void scan_scale_part(Page& page, const Run* bench) {
  page.heading(3, "p3-scan-scale", "Scan scale: 10^6 samples, clean and noisy, against Poisson");
  if (!bench) {
    page.missing("the scan-scale benchmark",
                 "/usr/bin/python3 bench/surface/scan_scale_bench.py --bin build/bin --mesh bun_zipper.ply --work W "
                 "--watertight --result-dir outputs/bench-scan-scale");
    return;
  }
  const json b = json_with_key(*bench, "rows");
  if (!b.is_object() || !b["rows"].is_array()) return;
  const auto input_of = [](const json& r) {
    const std::string points = format_number(r.value("points", 0.0));
    if (!r.value("noisy", false)) return points + " clean";
    return points + ", noise " + format_number(100 * r.value("noise", 0.0)) + "%, outliers " +
           format_number(100 * r.value("outliers", 0.0)) + "%";
  };
  ChartSpec c;
  c.title = "Scan scale: wall time against Chamfer to the mesh (exact point-to-triangle distances)";
  c.x = {"wall time", "s", true};
  c.y = {"Chamfer", "fraction of the bounding-box diagonal", true};
  c.lines = false;
  TableSpec t;
  t.id = "p3-scan-scale-table";
  t.title = "Scan scale: every method on every input, scored against the mesh the samples came from";
  t.columns = {"input", "method", "resolution", "wall (s)", "peak RSS (MB)", "Chamfer / diag",
               "Hausdorff (% of diag)", "F-score", "triangles"};
  std::map<std::string, std::size_t> series;
  for (const auto& r : b["rows"]) {
    // One series a method; each point names its input (and resolution).
    const std::string name = r.value("method", "?");
    auto wall = number_at(r, "wall_s"), chamfer = number_at(r, "chamfer_rel_diagonal");
    if (wall && chamfer) {
      auto [it, fresh] = series.emplace(name, c.series.size());
      if (fresh) c.series.push_back(Series{name, {}, {}, {}});
      Series& s = c.series[it->second];
      s.x.push_back(*wall);
      s.y.push_back(*chamfer);
      s.labels.push_back(input_of(r) + (r.contains("resolution") ? ", res " + format_number(r.value("resolution", 0.0)) : ""));
    }
    t.rows.push_back({input_of(r), r.value("method", "?"),
                      r.contains("resolution") ? num(number_at(r, "resolution")) : "-", num(wall, 3),
                      num(number_at(r, "peak_rss_mb"), 4), num(chamfer, 3),
                      num(r.contains("hausdorff_rel_diagonal") ? std::optional<double>(100 * r.value("hausdorff_rel_diagonal", 0.0))
                                                               : std::nullopt, 3),
                      num(number_at(r, "fscore"), 4), num(number_at(r, "triangles"))});
  }
  c.label = t.label = run_label(*bench) + (b.contains("distance") ? "; distances: " + b.value("distance", "") : "");
  c.source = "scan_scale_bench.py rows";
  page.chart(c);
  page.table(t);
}

}  // namespace

void problem3(Page& page, const Runs& runs) {
  std::vector<SurfaceRow> rows;
  std::map<std::string, std::size_t> index;
  const Run* experiment = nullptr;
  const Run* bench = first_of(runs, "vc3d-bench-surface");
  auto add = [&](SurfaceRow row) {
    if (row.metrics.contains("error")) return;
    const auto it = index.find(row.setting);
    if (it != index.end()) {
      const SurfaceRow& old = rows[it->second];
      if (is_quick(*row.run) && !is_quick(*old.run)) return;
      rows[it->second] = row;
    } else {
      index[row.setting] = rows.size();
      rows.push_back(row);
    }
  };
  for (const Run* r : runs) {
    if (r->tool == "vc3d-surface-experiment") {
      experiment = r;
      const json results = read_json(r->dir / "results.json");
      if (!results.is_array()) continue;
      for (const auto& j : results) {
        SurfaceRow row;
        row.setting = j.value("setting", setting_of(j));
        row.method = j.value("method", "?");
        row.metrics = j;
        row.dir = r->dir / "runs" / row.setting;
        row.run = r;
        add(row);
      }
    } else if (r->tool == "vc3d-reconstruct") {
      SurfaceRow row;
      row.metrics = read_json(r->dir / "metrics.json");
      if (!row.metrics.is_object()) continue;
      row.setting = setting_of(row.metrics);
      row.method = row.metrics.value("method", "?");
      row.dir = r->dir;
      row.run = r;
      add(row);
    }
  }
  auto find = [&](const std::string& s) -> const SurfaceRow* {
    const auto it = index.find(s);
    return it == index.end() ? nullptr : &rows[it->second];
  };
  const SurfaceRow* d1 = find("mls-d1");
  const SurfaceRow* any_mls = d1;
  for (const auto& r : rows) {
    if (!any_mls && r.method == "mls") any_mls = &r;
  }
  if (rows.empty()) {
    page.missing("a surface reconstruction",
                 "build/bin/vc3d-surface-experiment --reference ../shared/data/bunny/stanford_reconstruction/bun_zipper.ply "
                 "--output-dir outputs/surface-experiment");
  }

  page.heading(3, "p3-1", "3.1 MLS constraints: the points and their offsets, coloured by value");
  if (any_mls) {
    page.begin_block("gallery");
    std::vector<Figure> figures;
    if (auto p = any_mls->dir / "constraints.png"; fs::exists(p)) {
      figures.push_back({p, "constraints of " + any_mls->setting + ": blue f = -eps, grey f = 0, red f = +eps", {}, {}});
    }
    page.figures(figures, "p3-" + any_mls->setting);
    if (auto p = any_mls->dir / "constraints.ply"; fs::exists(p)) {
      std::string what;
      if (auto layer = ply_layer(p, page.options.max_points, page.options.max_faces, &what)) {
        ViewSpec v;
        v.key = "constraints:" + any_mls->setting;
        v.caption = "constraints of " + any_mls->setting + " (" + what + "), coloured by value";
        v.layers = {*layer};
        page.views({v});
      }
    }
    page.end_block();
    if (auto eps = number_at(any_mls->metrics, "epsilon/initial")) {
      page.markdown("epsilon: initial " + num(*eps) + ", smallest after the closest-point check " +
                    num(number_at(any_mls->metrics, "epsilon/min")) + ", mean " +
                    num(number_at(any_mls->metrics, "epsilon/mean")) + " (scene units).");
    }
  }

  page.heading(3, "p3-2", "3.2 MLS interpolation: voxel size, voxel number, degrees 0, 1, 2");
  {
    TableSpec t;
    t.title = "Voxel grids of the MLS reconstructions";
    t.columns = {"setting", "resolution", "voxel size", "voxels (x x y x z)", "voxels", "support radius h"};
    std::vector<Figure> figures;
    for (const auto& r : rows) {
      if (r.method != "mls") continue;
      const json& m = r.metrics;
      std::string cells = "-";
      if (m.contains("voxel_count") && m["voxel_count"].is_object()) {
        cells = format_number(m["voxel_count"].value("x", 0.0)) + " x " + format_number(m["voxel_count"].value("y", 0.0)) +
                " x " + format_number(m["voxel_count"].value("z", 0.0));
      }
      t.rows.push_back({r.setting, num(number_at(m, "resolution")), num(number_at(m, "voxel_size"), 5), cells,
                        num(number_at(m, "voxel_count/total")), num(number_at(m, "support_radius"), 5)});
      if (r.setting == "mls-d0" || r.setting == "mls-d1" || r.setting == "mls-d2") {
        if (auto p = r.dir / "mesh.png"; fs::exists(p)) {
          figures.push_back({p, r.setting + ": marching cubes of the degree-" + r.setting.substr(5) + " MLS implicit function", {}, {}});
        }
      }
    }
    if (!t.rows.empty()) {
      std::set<const Run*> srcs;
      for (const auto& r : rows) {
        if (r.method == "mls") srcs.insert(r.run);
      }
      t.label = joined_labels(srcs);
      page.table(t);
    }
    page.figures(figures, "p3-meshes");
  }

  page.heading(3, "p3-3", "3.3 Marching cubes: f0 against f1, and does f2 do better? Against the reference methods");
  if (!rows.empty()) {
    TableSpec t;
    t.id = "p3-table";
    t.title = "Problem 3: MLS degrees 0, 1, 2 and the reference methods against the scanned bunny (bun_zipper.ply)";
    t.columns = {"setting", "method", "degree", "time (s)", "Chamfer", "Hausdorff", "F-score", "triangles"};
    for (const auto& r : rows) {
      const json& m = r.metrics;
      t.rows.push_back({r.setting, r.method, r.method == "mls" ? num(number_at(m, "degree")) : "-",
                        num(number_at(m, "total_time_s"), 2), num(number_at(m, "quality/chamfer"), 5),
                        num(number_at(m, "quality/hausdorff"), 5), num(number_at(m, "quality/fscore"), 3),
                        num(number_at(m, "triangles"))});
      t.row_keys.push_back(r.setting);
    }
    std::set<const Run*> srcs;
    for (const auto& r : rows) srcs.insert(r.run);
    t.label = joined_labels(srcs);
    page.table(t);

    // Every mesh of the table, side by side with one camera, within the page's triangle budget.
    const int per_mesh = std::max<int>(500, std::min<long>(page.options.max_faces,
                                                            page.options.max_total_faces / std::max<std::size_t>(rows.size(), 1)));
    std::vector<ViewSpec> views;
    for (const auto& r : rows) {
      const fs::path mesh = r.dir / "mesh.ply";
      std::string what;
      auto layer = fs::exists(mesh) ? ply_layer(mesh, page.options.max_points, per_mesh, &what) : std::nullopt;
      if (!layer) continue;
      layer->colour = r.method == "mls" ? "#9fb4d6" : "#d6b49f";
      ViewSpec v;
      v.key = r.setting;
      v.caption = r.setting + " (" + what + ")";
      v.group = "p3";
      v.layers = {*layer};
      views.push_back(v);
    }
    if (!views.empty()) page.markdown("Every mesh of the table; drag any view, all turn together.");
    page.views(views);
  }
  page.markdown(mls_degree_reasoning());
  if (experiment) {
    if (auto a = run_file(*experiment, "answers.md"); !a.empty()) page.markdown(demoted(read_file(a)));
    if (auto p = run_file(*experiment, "side_by_side.png"); !p.empty()) {
      page.figures({{p, "degrees 0, 1, 2 and CGAL's Poisson (top), the constraints from four sides (bottom)", {}, {}}},
                   run_id(*experiment));
    }
  }

  // Speed against error: every method and setting of the table and of the benchmark.
  page.heading(3, "p3-speed", "Speed against error: surface reconstruction");
  {
    ChartSpec c;
    c.title = "Surface reconstruction: time against Chamfer to the scan";
    c.capability = "surface";
    c.x = {"end-to-end time", "s"};
    c.y = {"Chamfer to bun_zipper.ply", "scene units"};
    c.lines = false;
    const char* groups[] = {"MLS f0", "MLS f1", "MLS f2", "references"};
    std::vector<double> xs, ys;
    auto add_points = [&](const std::vector<std::tuple<int, double, double, std::string>>& pts, const std::string& suffix) {
      for (int g = 0; g < 4; ++g) {
        Series s{std::string(groups[g]) + suffix, {}, {}, {}};
        for (const auto& [grp, x, y, name] : pts) {
          if (grp != g) continue;
          s.x.push_back(x);
          s.y.push_back(y);
          s.labels.push_back(name);
          xs.push_back(x);
          ys.push_back(y);
        }
        if (!s.x.empty()) c.series.push_back(s);
      }
    };
    std::vector<std::tuple<int, double, double, std::string>> pts;
    for (const auto& r : rows) {
      auto t = number_at(r.metrics, "total_time_s"), ch = number_at(r.metrics, "quality/chamfer");
      if (t && ch) pts.emplace_back(group_of(r.method, r.metrics), *t, *ch, r.setting);
    }
    add_points(pts, "");
    std::set<const Run*> srcs;
    for (const auto& r : rows) srcs.insert(r.run);
    c.label = joined_labels(srcs);
    if (bench) {
      const json b = json_with_key(*bench, "runs");
      pts.clear();
      if (b.is_object()) {
        for (const auto& j : b["runs"]) {
          auto t = number_at(j, "time_s"), ch = number_at(j, "chamfer");
          if (t && ch) pts.emplace_back(group_of(j.value("method", "?"), j), *t, *ch, j.value("name", "?"));
        }
        add_points(pts, " (bench)");
        c.label += (c.label.empty() ? "" : "; ") + run_label(*bench, b);
      }
    }
    c.x.log = spans_decades(xs);
    c.y.log = spans_decades(ys);
    c.source = "results.json / metrics.json, vc3d-bench-surface runs";
    if (!c.series.empty()) page.chart(c);
    if (!bench) {
      page.missing("the surface benchmark", "build/bin/vc3d-bench-surface --quick > outputs/bench-surface/result.json");
    }
  }
  scan_scale_part(page, first_of(runs, "scan_scale_bench.py"));
  all_details(page, runs);
}

}  // namespace vc3d::report
