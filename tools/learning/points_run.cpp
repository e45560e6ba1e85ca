#include "points_run.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>

#include <torch/utils.h>

#include "vc3d/common/atomic_file.h"
#include "vc3d/geometry/ply_io.h"
#include "vc3d/rendering/image_io.h"
#include "vc3d/rendering/point_splat.h"

namespace vc3d::tools::points {
namespace {

namespace vl = vc3d::learning;

std::string fmt(double v, int precision = 5) {
  std::ostringstream s;
  s << std::setprecision(precision) << v;
  return s.str();
}

nlohmann::json to_json(const vl::EvalMetrics& m) {
  return {{"own_loss", m.own_loss}, {"chamfer", m.chamfer}, {"hausdorff", m.hausdorff}, {"fscore", m.fscore}};
}

// A cloud in the data set's camera frame (+X left, +Y up, +Z forward, NDC x = focal X / Z, the
// rendering camera's convention) splatted into a C x C cell, shaded darker with depth.
torch::Tensor draw_cloud(const torch::Tensor& points, double focal, int C, const torch::Tensor& colour) {
  rendering::PerspectiveCamera camera;
  camera.R = torch::eye(3, torch::kDouble);
  camera.T = torch::zeros({3}, torch::kDouble);
  camera.focal_length = {focal, focal};
  camera.image_size = {C, C};
  const torch::Tensor p = points.to(torch::kDouble);
  const torch::Tensor z = p.select(1, 2);
  const torch::Tensor shade = (0.75 - 0.5 * (z - z.mean())).clamp(0.25, 1.0);
  rendering::PointSplatOptions splat;
  splat.radius = 3.0 / (C - 1);  // 1.5 pixels
  splat.points_per_pixel = 4;
  return rendering::splat_points(p, shade.unsqueeze(1) * colour.to(torch::kDouble), camera, splat);
}

}  // namespace

RunLog::RunLog(std::filesystem::path out, std::string label, int epochs, const std::vector<vl::EpochRecord>& before)
    : out_(std::move(out)), label_(std::move(label)), epochs_(epochs) {
  csv_ = "epoch,evaluated,train_loss,grad_fraction,eval_own_loss,eval_chamfer,eval_hausdorff,eval_fscore,seconds\n";
  for (const auto& r : before) add(r);
}

void RunLog::add(const vl::EpochRecord& r) {
  std::ostringstream csv;
  csv << r.epoch << ',' << (r.evaluated ? 1 : 0) << ',' << fmt(r.train_loss, 8) << ',' << fmt(r.grad_fraction, 6) << ','
      << fmt(r.eval.own_loss, 8) << ',' << fmt(r.eval.chamfer, 8) << ',' << fmt(r.eval.hausdorff, 8) << ','
      << fmt(r.eval.fscore, 6) << ',' << fmt(r.seconds, 4) << '\n';
  csv_ += csv.str();
  json_.push_back({{"epoch", r.epoch}, {"evaluated", r.evaluated}, {"train_loss", r.train_loss},
                   {"grad_fraction", r.grad_fraction}, {"eval", to_json(r.eval)}, {"seconds", r.seconds}});
}

void RunLog::operator()(const vl::EpochRecord& r) {
  add(r);
  std::filesystem::create_directories(out_);
  write_text_atomically(out_ / "history.csv", csv_);
  write_text_atomically(out_ / "history.json", json_.dump(1));
  std::cerr << "vc3d-points: " << label_ << " epoch " << r.epoch << "/" << epochs_ << " train " << fmt(r.train_loss);
  if (r.evaluated)
    std::cerr << " eval " << fmt(r.eval.own_loss) << " CD " << fmt(r.eval.chamfer) << " HD " << fmt(r.eval.hausdorff)
              << " F " << fmt(r.eval.fscore, 3);
  std::cerr << " (" << fmt(r.seconds, 3) << " s)\n";
}

void write_run(const std::filesystem::path& out, const vl::PointsRunOptions& o, const vl::PointsRunResult& result,
               int grid_views) {
  std::filesystem::create_directories(out);
  const vl::CubeSamples& eval = result.eval;
  const std::int64_t K = eval.images.size(0);
  const int G = static_cast<int>(std::min<std::int64_t>(grid_views, K));
  const int C = 128;
  const torch::Tensor gt_colour = torch::tensor({120.0, 200.0, 255.0}) / 255;
  const torch::Tensor pred_colour = torch::tensor({255.0, 170.0, 80.0}) / 255;
  std::vector<torch::Tensor> rows;
  for (int g = 0; g < G; ++g) {
    const std::int64_t k = (g * K) / G;
    const std::string name =
        std::to_string(eval.cube[k].item<std::int64_t>()) + "_" + std::to_string(eval.view[k].item<std::int64_t>());
    for (const auto& [suffix, cloud] : {std::pair<std::string, torch::Tensor>{"pred", result.predictions[k]},
                                        std::pair<std::string, torch::Tensor>{"gt", result.eval_target[k]}}) {
      geometry::PointCloud pc;
      const torch::Tensor d = cloud.to(torch::kDouble).contiguous();
      pc.points = Eigen::Map<const geometry::Points>(d.data_ptr<double>(), d.size(0), 3);
      geometry::write_ply_points(out / "predictions" / (name + "_" + suffix + ".ply"), pc,
                                 geometry::PlyWriteOptions{true, true});
    }
    // The input image, nearest-neighbour resized to C x C.
    const torch::Tensor image = eval.images[k].permute({1, 2, 0});
    const torch::Tensor pick = torch::div(torch::arange(C, torch::kLong) * image.size(0), C, "floor");
    const torch::Tensor input = image.index_select(0, pick).index_select(1, pick).to(torch::kFloat);
    rows.push_back(torch::cat({input, draw_cloud(result.eval_target[k], result.meta.focal, C, gt_colour),
                               draw_cloud(result.predictions[k], result.meta.focal, C, pred_colour)},
                              1));
  }
  if (!rows.empty()) rendering::write_png(out / "predictions.png", torch::cat(rows, 0));
  const nlohmann::json metrics = {{"variant", vl::to_string(o.variant)}, {"loss", vl::to_string(o.train.loss)},
                                  {"eval", to_json(result.final_eval)},  {"seconds", result.seconds},
                                  {"train_cubes", result.train_cubes},   {"eval_cubes", result.eval_cubes},
                                  {"fscore_threshold", o.train.fscore_threshold}};
  write_text_atomically(out / "metrics.json", metrics.dump(1));
}

void write_experiment(const std::filesystem::path& out, const vl::PointsRunOptions& base,
                      const vl::PointsExperiment& experiment) {
  using vl::CubeVariant;
  using vl::PointsLoss;
  auto final_eval = [&](CubeVariant v, PointsLoss l) -> const vl::EvalMetrics& {
    return vl::find_run(experiment, v, l).result.final_eval;
  };
  const vl::EvalMetrics& cd_clean = final_eval(CubeVariant::clean, PointsLoss::chamfer);
  const vl::EvalMetrics& hd_clean = final_eval(CubeVariant::clean, PointsLoss::hausdorff);
  const vl::EvalMetrics& cd_noisy = final_eval(CubeVariant::noisy, PointsLoss::chamfer);
  const vl::EvalMetrics& hd_noisy = final_eval(CubeVariant::noisy, PointsLoss::hausdorff);
  const vl::PointsRunResult& first = experiment.runs.front().result;
  const std::int64_t K = first.eval.points.size(0);
  const int threads = torch::get_num_threads();

  nlohmann::json table = nlohmann::json::array();
  std::ostringstream md;
  md << "# Single image to point cloud: four trainings and the mean-shape baseline\n\n"
     << "Evaluation on " << first.eval_cubes.size() << " held-out cubes (" << K << " views); every metric except the "
     << "own-loss column is against the clean ground truth. CD: squared Chamfer (chamfer_distance), HD: Hausdorff, "
     << "F: F-score at " << base.train.fscore_threshold << " scene units.\n\n"
     << "| model | training targets | training loss | own loss (eval) | CD | HD | F | CD / CD of clean-CD model | time (s) |\n"
     << "|---|---|---|---|---|---|---|---|---|\n";
  for (const vl::PointsExperimentRun& r : experiment.runs) {
    const vl::EvalMetrics& m = r.result.final_eval;
    const std::string name = vl::run_name(r.variant, r.loss);
    md << "| " << name << " | " << vl::to_string(r.variant) << " | " << vl::to_string(r.loss) << " | "
       << fmt(m.own_loss) << " | " << fmt(m.chamfer) << " | " << fmt(m.hausdorff) << " | " << fmt(m.fscore, 3) << " | "
       << fmt(m.chamfer / cd_clean.chamfer, 3) << " | " << fmt(r.result.seconds, 4) << " |\n";
    table.push_back({{"model", name}, {"variant", vl::to_string(r.variant)}, {"loss", vl::to_string(r.loss)},
                     {"eval", to_json(m)}, {"seconds", r.result.seconds}});
  }
  for (const auto& [name, m] : {std::pair<std::string, vl::EvalMetrics>{"mean_shape_pooled", experiment.mean_shape_pooled},
                                std::pair<std::string, vl::EvalMetrics>{"mean_shape_fitted", experiment.mean_shape_fitted}}) {
    md << "| " << name << " | clean | - | " << fmt(m.chamfer) << " (CD) | " << fmt(m.chamfer) << " | "
       << fmt(m.hausdorff) << " | " << fmt(m.fscore, 3) << " | " << fmt(m.chamfer / cd_clean.chamfer, 3) << " | - |\n";
    table.push_back({{"model", name}, {"variant", "clean"}, {"loss", "none"}, {"eval", to_json(m)}});
  }
  const double ratio_fitted = experiment.mean_shape_fitted.chamfer / cd_clean.chamfer;
  const double ratio_pooled = experiment.mean_shape_pooled.chamfer / cd_clean.chamfer;
  md << "\nThe clean CD model's evaluation Chamfer is " << fmt(ratio_fitted, 3)
     << "x lower than the fitted mean shape's and " << fmt(ratio_pooled, 3) << "x lower than the pooled mean cloud's.\n"
     << "\nTotal experiment time: " << fmt(experiment.seconds, 4) << " s on " << threads << " threads.\n";
  write_text_atomically(out / "table.md", md.str());
  write_text_atomically(out / "table.json",
                        nlohmann::json{{"rows", table}, {"seconds", experiment.seconds}, {"threads", threads},
                                       {"cd_ratio_fitted_mean_shape", ratio_fitted},
                                       {"cd_ratio_pooled_mean_shape", ratio_pooled}}
                            .dump(1));

  // analysis.md: the measurements behind "why is HD less used in practice?".
  auto mean_grad = [](const std::vector<vl::EpochRecord>& h) {
    double s = 0;
    for (const auto& r : h) s += r.grad_fraction;
    return s / h.size();
  };
  auto at_fraction = [](const std::vector<vl::EpochRecord>& h, double f) {
    const std::size_t i = std::min(h.size() - 1, static_cast<std::size_t>(std::ceil(f * h.size())) - 1);
    return h[i];
  };
  const int P = base.model.num_points;
  std::ostringstream an;
  an << "# Why is the Hausdorff loss less used in practice? Measurements\n\n"
     << "All numbers come from this experiment's runs (see table.md and each run's history.csv).\n\n"
     << "## 1. How many predicted points receive a gradient\n\n"
     << "Mean over all training steps of the fraction of the " << P
     << " predicted points whose loss gradient is non-zero:\n\n| model | fraction of points with a gradient |\n|---|---|\n";
  for (const auto& r : experiment.runs)
    an << "| " << vl::run_name(r.variant, r.loss) << " | " << fmt(mean_grad(r.result.history), 4) << " |\n";
  an << "\nThe Hausdorff loss is a max over one pair: per cloud and step, at most one predicted point (the farthest "
        "one, or the nearest to the farthest ground-truth point) is moved, i.e. at most 1/"
     << P << " of the points; Chamfer moves every predicted point each step.\n\n"
     << "## 2. Convergence (evaluation Chamfer against clean ground truth)\n\n"
     << "| model | after 25% of epochs | after 50% | after 100% |\n|---|---|---|---|\n";
  for (const auto& r : experiment.runs)
    an << "| " << vl::run_name(r.variant, r.loss) << " | " << fmt(at_fraction(r.result.history, 0.25).eval.chamfer)
       << " | " << fmt(at_fraction(r.result.history, 0.5).eval.chamfer) << " | "
       << fmt(r.result.history.back().eval.chamfer) << " |\n";
  an << "\n## 3. Sensitivity to the noisy set's outliers\n\n"
     << "Evaluation metrics against the clean ground truth when trained on noisy instead of clean targets "
        "(ratio noisy / clean; 1 means no degradation):\n\n| loss | CD ratio | HD ratio | F clean -> noisy |\n|---|---|---|---|\n";
  for (const PointsLoss loss : {PointsLoss::chamfer, PointsLoss::hausdorff}) {
    const vl::EvalMetrics& c = final_eval(CubeVariant::clean, loss);
    const vl::EvalMetrics& n = final_eval(CubeVariant::noisy, loss);
    an << "| " << vl::to_string(loss) << " | " << fmt(n.chamfer / c.chamfer, 3) << " | "
       << fmt(n.hausdorff / c.hausdorff, 3) << " | " << fmt(c.fscore, 3) << " -> " << fmt(n.fscore, 3) << " |\n";
  }
  an << "\n## 4. Reading\n\n"
     << "- On clean data the HD-trained model's evaluation Chamfer is " << fmt(hd_clean.chamfer / cd_clean.chamfer, 3)
     << "x that of the CD-trained model, and its own metric (HD) is " << fmt(hd_clean.hausdorff, 4)
     << " against the CD model's " << fmt(cd_clean.hausdorff, 4) << ".\n"
     << "- Training with HD on noisy targets changes the evaluation HD by a factor "
     << fmt(hd_noisy.hausdorff / hd_clean.hausdorff, 3) << " and CD by " << fmt(hd_noisy.chamfer / hd_clean.chamfer, 3)
     << "; for CD training the factors are " << fmt(cd_noisy.hausdorff / cd_clean.hausdorff, 3) << " and "
     << fmt(cd_noisy.chamfer / cd_clean.chamfer, 3) << ".\n"
     << "- The Hausdorff loss is decided by a single worst point of either cloud, so an outlier in the target "
        "(the noisy set has outliers by construction) sets the loss and receives all of the gradient, while the "
        "rest of the prediction gets none; Chamfer averages over all points, so its gradient is dense and its value "
        "robust to a few outliers. That sparse, outlier-driven gradient is why HD is mostly used as an evaluation "
        "metric (worst-case error) rather than as a training loss.\n";
  write_text_atomically(out / "analysis.md", an.str());
}

}  // namespace vc3d::tools::points
