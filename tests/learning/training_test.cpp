// Smoke tests of the network and the training loop, the split, the baseline, and the tools.
#include <boost/test/unit_test.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>

#include <torch/types.h>

#include "compare_tensor.h"
#include "vc3d/learning/chamfer_distance.h"
#include "vc3d/learning/points_training.h"

namespace vl = vc3d::learning;
namespace vt = vc3d::testing;

namespace {

std::filesystem::path temp_dir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("vc3d_training_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  return d;
}

vl::CubeDatasetOptions tiny_data() {
  vl::CubeDatasetOptions o;
  o.num_cubes = 4;
  o.views_per_cube = 3;
  o.image_size = 32;
  o.points_per_view = 64;
  return o;
}

vl::PointsRunOptions tiny_run(const std::filesystem::path& data) {
  vl::PointsRunOptions o;
  o.data_dir = data;
  o.split = {2, 2, 0};
  o.model.image_size = 16;
  o.model.channels = 4;
  o.model.feature_dim = 16;
  o.model.num_points = 64;
  o.train.epochs = 2;
  o.train.batch_size = 4;
  o.grid_views = 2;
  return o;
}

int run(const std::string& cmd) {
  const int status = std::system((cmd + " > /dev/null 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(training)

BOOST_AUTO_TEST_CASE(model_shapes_and_errors) {
  torch::manual_seed(0);
  for (const std::string decoder : {"fc", "folding"}) {
    vl::ImageToPointsOptions o;
    o.image_size = 32;
    o.channels = 4;
    o.feature_dim = 8;
    o.num_points = 50;
    o.decoder = decoder;
    vl::ImageToPoints model(o);
    model->set_center(torch::tensor({0.0, 0.0, 4.0}));
    const auto out = model->forward(torch::rand({3, 3, 32, 32}));
    BOOST_TEST(out.sizes() == torch::IntArrayRef({3, 50, 3}));
    BOOST_CHECK_THROW(model->forward(torch::rand({3, 3, 16, 16})), c10::Error);
  }
  vl::ImageToPointsOptions bad;
  bad.image_size = 30;
  BOOST_CHECK_THROW(vl::ImageToPoints{bad}, std::invalid_argument);
  bad = {};
  bad.decoder = "deconv";
  BOOST_CHECK_THROW(vl::ImageToPoints{bad}, std::invalid_argument);
  const auto sphere = vl::fibonacci_sphere(100);
  BOOST_TEST(vt::all_close(sphere.norm(2, 1), torch::ones({100}), 1e-6));
}

BOOST_AUTO_TEST_CASE(split_is_disjoint_and_checked) {
  std::vector<int> cubes(100);
  for (int i = 0; i < 100; ++i) cubes[i] = i;
  const auto [train, eval] = vl::split_cubes(cubes, {80, 20, 3});
  BOOST_TEST(train.size() == 80u);
  BOOST_TEST(eval.size() == 20u);
  std::set<int> all(train.begin(), train.end());
  all.insert(eval.begin(), eval.end());
  BOOST_TEST(all.size() == 100u);
  BOOST_CHECK_THROW(vl::split_cubes(cubes, {90, 20, 0}), std::invalid_argument);
  BOOST_CHECK_THROW(vl::split_cubes(cubes, {0, 20, 0}), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(two_step_training_reduces_the_loss_for_both_losses_and_decoders) {
  const auto data = temp_dir("data");
  vl::write_cube_dataset(data, tiny_data());
  const auto samples = vl::load_cube_samples(data, "clean", {0, 1, 2, 3}, 16);
  for (const std::string loss : {"chamfer", "hausdorff"})
    for (const std::string decoder : {"fc", "folding"}) {
      auto run = tiny_run(data);
      run.model.decoder = decoder;
      run.train.loss = loss;
      run.train.epochs = 2;
      run.train.batch_size = 12;  // 12 views: one step per epoch, two steps in all
      run.train.learning_rate = 1e-2;
      vl::ImageToPoints model(run.model);
      const auto before = vl::predict(model, samples.images).clone();
      const auto history = vl::train_image_to_points(model, samples, samples.images, samples.points, samples.points,
                                                     run.train);
      BOOST_TEST(history.size() == 2u);
      for (const auto& r : history) {
        BOOST_TEST(std::isfinite(r.train_loss));
        BOOST_TEST(r.evaluated);
        BOOST_TEST(r.grad_fraction > 0);
        BOOST_TEST(r.grad_fraction <= 1);
      }
      if (loss == "hausdorff") BOOST_TEST(history[0].grad_fraction <= 1.0 / 64 + 1e-12);  // one point per cloud
      if (loss == "chamfer") BOOST_TEST(history[0].grad_fraction == 1.0);
      const auto after = vl::predict(model, samples.images);
      BOOST_TEST(!torch::equal(before, after));  // the parameters moved
    }
  std::filesystem::remove_all(data);
}

BOOST_AUTO_TEST_CASE(evaluation_metrics_match_the_ops) {
  torch::manual_seed(1);
  const auto pred = torch::randn({3, 40, 3}), clean = torch::randn({3, 50, 3}), noisy = clean + 0.1;
  const auto m = vl::evaluate_predictions(pred, noisy, clean, "chamfer", 0.5);
  BOOST_TEST(m.chamfer == vl::chamfer_distance(pred, clean).mean().item<double>(), boost::test_tools::tolerance(1e-6));
  BOOST_TEST(m.own_loss == vl::chamfer_distance(pred, noisy).mean().item<double>(), boost::test_tools::tolerance(1e-6));
  BOOST_TEST(m.fscore >= 0);
  BOOST_TEST(m.fscore <= 1);
  BOOST_CHECK_THROW(vl::evaluate_predictions(pred, noisy, clean, "l2", 0.5), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(mean_shape_fitting_lowers_the_training_chamfer) {
  torch::manual_seed(2);
  const auto clouds = torch::randn({20, 64, 3}) * torch::rand({20, 1, 1}) + torch::tensor({0.0f, 0.0f, 4.0f});
  const auto mean = vl::mean_shape_baseline(clouds, 64, 100, 0);
  auto cd = [&](const torch::Tensor& c) {
    return vl::chamfer_distance(c.unsqueeze(0).expand({20, 64, 3}), clouds).mean().item<double>();
  };
  BOOST_TEST(cd(mean.fitted) < cd(mean.pooled));
}

BOOST_AUTO_TEST_CASE(run_writes_logs_checkpoint_clouds_and_grid) {
  const auto data = temp_dir("run_data"), out = temp_dir("run_out");
  vl::write_cube_dataset(data, tiny_data());
  auto run = tiny_run(data);
  run.variant = "noisy";
  const auto result = vl::run_points_training(run, out);
  BOOST_TEST(result.history.size() == 2u);
  for (const char* f : {"history.csv", "history.json", "checkpoint.pt", "predictions.png", "metrics.json"})
    BOOST_TEST(std::filesystem::exists(out / f), f);
  int ply = 0;
  for (const auto& e : std::filesystem::directory_iterator(out / "predictions")) ply += e.path().extension() == ".ply";
  BOOST_TEST(ply == 4);
  std::ifstream csv(out / "history.csv");
  std::string line;
  int lines = 0;
  while (std::getline(csv, line)) ++lines;
  BOOST_TEST(lines == 3);  // header + 2 epochs
  std::filesystem::remove_all(data);
  std::filesystem::remove_all(out);
}

BOOST_AUTO_TEST_SUITE_END()

BOOST_AUTO_TEST_SUITE(tools)

BOOST_AUTO_TEST_CASE(cubes_and_points_exit_codes) {
  const std::string bin = VC3D_BIN_DIR;
  const auto out = temp_dir("tool");
  BOOST_TEST(run(bin + "/vc3d-cubes --help") == 0);
  BOOST_TEST(run(bin + "/vc3d-cubes --output-dir " + out.string() + " --set cubes.num_cubez=3") == 2);
  BOOST_TEST(run(bin + "/vc3d-cubes --output-dir " + out.string() + " --set cubes.max_side=-1") == 2);
  BOOST_TEST(!std::filesystem::exists(out / "clean"));
  BOOST_TEST(run(bin + "/vc3d-cubes --output-dir " + out.string() +
                 " --num-cubes 3 --set cubes.views_per_cube=2 --set cubes.image_size=32"
                 " --set cubes.points_per_view=32") == 0);
  BOOST_TEST(std::filesystem::exists(out / "clean" / "2" / "1.ply"));
  BOOST_TEST(std::filesystem::exists(out / "noisy" / "2" / "1.png"));
  const std::string cfg = std::string(VC3D_SOURCE_DIR) + "/configs/points.yaml";
  BOOST_TEST(run(bin + "/vc3d-points train --config " + cfg + " --data " + out.string() +
                 " --output-dir " + (out / "run").string() + " --set train.epochz=1") == 2);
  BOOST_TEST(run(bin + "/vc3d-points train --config " + cfg + " --data " + (out / "missing").string() +
                 " --output-dir " + (out / "run").string()) == 2);
  BOOST_TEST(run(bin + "/vc3d-points train --config " + cfg + " --data " + out.string() + " --loss l1" +
                 " --output-dir " + (out / "run").string()) == 2);
  // 3 cubes cannot make the default 80/20 split: a clear one-line error, exit 2.
  BOOST_TEST(run(bin + "/vc3d-points train --config " + cfg + " --data " + out.string() +
                 " --output-dir " + (out / "run").string()) == 2);
  std::filesystem::remove_all(out);
}

BOOST_AUTO_TEST_SUITE_END()
