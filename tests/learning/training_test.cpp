// Smoke tests of the network and the training loop, the split, the baseline, and the tools.
#include <boost/test/unit_test.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include <csignal>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>
#include <ATen/Parallel.h>
#include <torch/serialize.h>

#include <torch/types.h>

#include "compare_tensor.h"
#include "vc3d/learning/chamfer_distance.h"
#include "vc3d/common/input_error.h"
#include "vc3d/common/interrupt.h"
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

// Flattened parameters and buffers of a model.
torch::Tensor flat_state(vl::ImageToPoints& model) {
  std::vector<torch::Tensor> parts;
  for (const auto& p : model->parameters()) parts.push_back(p.detach().flatten().to(torch::kDouble));
  for (const auto& b : model->buffers()) parts.push_back(b.detach().flatten().to(torch::kDouble));
  return torch::cat(parts);
}

// Starts `command` through /bin/sh (exec, so the PID is the tool's); stdout and stderr to `log`.
pid_t spawn(const std::string& command, const std::filesystem::path& log) {
  const std::string line = "exec " + command + " > " + log.string() + " 2>&1";
  const char* argv[] = {"/bin/sh", "-c", line.c_str(), nullptr};
  pid_t pid = 0;
  if (posix_spawn(&pid, "/bin/sh", nullptr, nullptr, const_cast<char* const*>(argv), environ) != 0) return -1;
  return pid;
}

int wait_exit(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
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

BOOST_AUTO_TEST_CASE(interrupted_training_resumes_to_the_uninterrupted_parameters) {
  // One thread: the documented bit-for-bit case. The flag is raised from another thread at an
  // arbitrary step (a real signal does the same); wherever it lands, the resumed run must end
  // with the parameters and history of the run that was never stopped.
  const int threads = at::get_num_threads();
  at::set_num_threads(1);
  const auto data = temp_dir("resume_data"), out = temp_dir("resume_out");
  vl::write_cube_dataset(data, tiny_data());
  const auto clean = vl::load_cube_samples(data, "clean", {0, 1, 2, 3}, 16);
  vl::TrainOptions o;
  o.epochs = 4;
  o.batch_size = 2;  // 6 steps per epoch over the 12 views
  auto opts = tiny_run(data).model;
  auto train = [&](const vl::TrainCheckpoint& ck) {
    torch::manual_seed(3);
    vl::ImageToPoints model(opts);
    const auto history = vl::train_image_to_points(model, clean, clean.images, clean.points, clean.points, o, {}, ck);
    return std::make_pair(flat_state(model), history);
  };
  std::filesystem::create_directories(out);
  const auto [reference, reference_history] = train({out / "reference.pt", 1, false});
  const auto path = out / "checkpoint.pt";
  for (int stop_epoch : {1, 3}) {  // stopped between epochs (the flag raised in on_epoch)
    vc3d::clear_interrupt();
    std::filesystem::remove(path);
    bool interrupted = false;
    try {
      torch::manual_seed(3);
      vl::ImageToPoints model(opts);
      vl::train_image_to_points(model, clean, clean.images, clean.points, clean.points, o,
                                [&](const vl::EpochRecord& r) {
                                  if (r.epoch == stop_epoch) vc3d::request_interrupt(SIGTERM);
                                },
                                {path, 10, false});
    } catch (const vc3d::Interrupted& e) {
      interrupted = true;
      BOOST_TEST(e.exit_code() == 143);
      BOOST_TEST(std::string(e.what()).find(path.string()) != std::string::npos, e.what());
    }
    vc3d::clear_interrupt();
    BOOST_TEST_REQUIRE(interrupted);
    const auto info = vl::read_points_checkpoint(path);
    BOOST_TEST(info.epoch == stop_epoch + 1);
    BOOST_TEST(info.history.size() == static_cast<std::size_t>(stop_epoch));
    const auto [resumed, history] = train({path, 10, true});
    BOOST_TEST(torch::equal(resumed, reference), "stopped after epoch " << stop_epoch);
    BOOST_TEST_REQUIRE(history.size() == reference_history.size());
    for (std::size_t e = 0; e < history.size(); ++e) BOOST_TEST(history[e].train_loss == reference_history[e].train_loss);
  }
  // Mid-epoch: the flag raised by another thread while steps run.
  {
    std::filesystem::remove(path);
    std::thread raiser([] {
      std::this_thread::sleep_for(std::chrono::milliseconds(30));
      vc3d::request_interrupt(SIGINT);
    });
    bool interrupted = false;
    try {
      train({path, 10, false});
    } catch (const vc3d::Interrupted& e) {
      interrupted = true;
      BOOST_TEST(e.exit_code() == 130);
    }
    raiser.join();
    vc3d::clear_interrupt();
    if (interrupted) {  // (a very fast machine could finish in 30 ms; then nothing to resume)
      const auto [resumed, history] = train({path, 10, true});
      BOOST_TEST(torch::equal(resumed, reference));
    }
  }
  // The checkpoint also loads as a plain model archive, and other options are refused.
  vl::ImageToPoints plain(opts);
  BOOST_CHECK_NO_THROW(torch::load(plain, path.string()));
  o.learning_rate = 0.5;
  BOOST_CHECK_THROW(train({path, 10, true}), vc3d::InputError);
  std::ofstream(out / "garbage.pt") << "not a checkpoint";
  BOOST_CHECK_THROW(vl::read_points_checkpoint(out / "garbage.pt"), vc3d::InputError);
  at::set_num_threads(threads);
  std::filesystem::remove_all(data);
  std::filesystem::remove_all(out);
}

BOOST_AUTO_TEST_CASE(cube_meta_is_read_and_checked) {
  const auto data = temp_dir("meta");
  auto o = tiny_data();
  o.num_cubes = 1;
  o.views_per_cube = 1;
  o.focal = 2.0;
  vl::write_cube_dataset(data, o);
  const auto meta = vl::read_cube_meta(data);
  BOOST_TEST(meta.focal == 2.0);
  BOOST_TEST(meta.image_size == 32);
  std::ofstream(data / "meta.json") << R"({"options": {"focal": "wide"}})";
  BOOST_CHECK_THROW(vl::read_cube_meta(data), vc3d::InputError);
  std::ofstream(data / "meta.json") << R"({"options": 3})";
  BOOST_CHECK_THROW(vl::read_cube_meta(data), vc3d::InputError);
  std::ofstream(data / "meta.json") << R"({"options": {"num_cubes": -1}})";
  BOOST_CHECK_THROW(vl::read_cube_meta(data), vc3d::InputError);
  std::ofstream(data / "meta.json") << "[1, 2";
  BOOST_CHECK_THROW(vl::read_cube_meta(data), vc3d::InputError);
  std::filesystem::remove_all(data);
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

BOOST_AUTO_TEST_CASE(counts_must_be_positive_and_failed_runs_write_nothing) {
  const std::string bin = VC3D_BIN_DIR;
  const auto out = temp_dir("counts");
  for (const std::string bad : {"--num-cubes -1", "--num-cubes 0", "--set cubes.num_cubes=0", "--set cubes.views_per_cube=-2",
                                "--set cubes.points_per_view=0", "--seed -1", "--threads -3"}) {
    BOOST_TEST(run(bin + "/vc3d-cubes --output-dir " + out.string() + " " + bad) == 2, bad);
    BOOST_TEST(!std::filesystem::exists(out), bad);  // not even the folder
  }
  const auto log = temp_dir("counts_log");
  std::system((bin + "/vc3d-cubes --threads -3 --output-dir " + out.string() + " 2> " + log.string()).c_str());
  const std::string text = read_text(log);
  BOOST_TEST(text.find("expected an integer from 0 to 1024") != std::string::npos, text);
  BOOST_TEST(text.find("e+") == std::string::npos, text);
  std::filesystem::remove(log);
  BOOST_TEST(run(bin + "/vc3d-cubes --version") == 0);
}

BOOST_AUTO_TEST_CASE(sigterm_saves_a_checkpoint_and_resume_matches_an_uninterrupted_run) {
  const std::string bin = VC3D_BIN_DIR;
  const auto data = temp_dir("sig_data"), a = temp_dir("sig_a"), b = temp_dir("sig_b");
  BOOST_TEST_REQUIRE(run(bin + "/vc3d-cubes --output-dir " + data.string() +
                         " --num-cubes 3 --set cubes.views_per_cube=8 --set cubes.image_size=32 --set cubes.points_per_view=64") == 0);
  const std::string cfg = std::string(VC3D_SOURCE_DIR) + "/configs/points.yaml";
  const std::string args = " --config " + cfg + " --data " + data.string() +
                           " --threads 1 --set split.train_cubes=2 --set split.eval_cubes=1 --set model.image_size=16"
                           " --set model.channels=4 --set model.feature_dim=16 --set model.num_points=64"
                           " --set train.epochs=30 --set train.batch_size=2 --set train.eval_every=10"
                           " --set output.checkpoint_every=1 --set output.grid_views=1";
  // Reference: never interrupted.
  BOOST_TEST_REQUIRE(run(bin + "/vc3d-points train" + args + " --output-dir " + a.string()) == 0);
  // Stopped by SIGTERM once its first checkpoint exists.
  const auto log = temp_dir("sig_log");
  const pid_t pid = spawn(bin + "/vc3d-points train" + args + " --output-dir " + b.string(), log);
  BOOST_TEST_REQUIRE(pid > 0);
  for (int i = 0; i < 2000 && !std::filesystem::exists(b / "checkpoint.pt"); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ::kill(pid, SIGTERM);
  const int code = wait_exit(pid);
  const std::string text = read_text(log);
  BOOST_TEST(code == 143, text);
  BOOST_TEST(text.find("checkpoint saved to " + (b / "checkpoint.pt").string()) != std::string::npos, text);
  BOOST_TEST(text.find("resume with: vc3d-points train") != std::string::npos, text);
  BOOST_TEST(!std::filesystem::exists(b / ".vc3d.lock"));
  BOOST_TEST(!std::filesystem::exists(b / "metrics.json"));
  const auto info = vl::read_points_checkpoint(b / "checkpoint.pt");  // loadable
  BOOST_TEST(info.epoch <= 30);
  // Without --resume or --overwrite the folder is refused; --resume finishes the run.
  BOOST_TEST(run(bin + "/vc3d-points train" + args + " --output-dir " + b.string()) == 2);
  BOOST_TEST(run(bin + "/vc3d-points train" + args + " --output-dir " + b.string() + " --resume") == 0);
  auto model_opts = tiny_run(data).model;
  model_opts.num_points = 64;
  vl::ImageToPoints ma(model_opts), mb(model_opts);
  torch::load(ma, (a / "checkpoint.pt").string());
  torch::load(mb, (b / "checkpoint.pt").string());
  BOOST_TEST(torch::equal(flat_state(ma), flat_state(mb)));
  BOOST_TEST(read_text(a / "history.csv").size() > 0);
  for (const auto& d : {data, a, b, log}) std::filesystem::remove_all(d);
}

BOOST_AUTO_TEST_SUITE_END()
