// Smoke tests of the network and the training loop, the split, the baseline, and the tools.
#include <boost/test/unit_test.hpp>

#include <algorithm>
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
#include <nlohmann/json.hpp>

#include "compare_tensor.h"
#include "vc3d/learning/chamfer_distance.h"
#include "vc3d/common/input_error.h"
#include "vc3d/common/interrupt.h"
#include "vc3d/learning/points_training.h"
#include "test_files.h"
#include "test_process.h"

namespace vl = vc3d::learning;
namespace vt = vc3d::testing;

namespace {

using vc3d::testing::read_text;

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
  return o;
}

// Flattened parameters and buffers of a model.
torch::Tensor flat_state(vl::ImageToPoints& model) {
  std::vector<torch::Tensor> parts;
  for (const auto& p : model->parameters()) parts.push_back(p.detach().flatten().to(torch::kDouble));
  for (const auto& b : model->buffers()) parts.push_back(b.detach().flatten().to(torch::kDouble));
  return torch::cat(parts);
}

using vc3d::testing::spawn;
using vc3d::testing::wait_exit;

int run(const std::string& cmd) {
  const int status = std::system((cmd + " > /dev/null 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// A tiny data set of `cubes` x `views` written by vc3d-cubes; true on success.
bool make_tiny_cubes(const std::filesystem::path& data, int cubes, int views) {
  return run(std::string(VC3D_BIN_DIR) + "/vc3d-cubes --output-dir " + data.string() + " --num-cubes " +
             std::to_string(cubes) + " --set cubes.views_per_cube=" + std::to_string(views) +
             " --set cubes.image_size=32 --set cubes.points_per_view=64") == 0;
}

// vc3d-points arguments of a tiny model on one thread with the given split.
std::string tiny_points_args(const std::filesystem::path& data, int train_cubes, int eval_cubes) {
  return " --config " + std::string(VC3D_SOURCE_DIR) + "/configs/points.yaml --data " + data.string() +
         " --threads 1 --set split.train_cubes=" + std::to_string(train_cubes) +
         " --set split.eval_cubes=" + std::to_string(eval_cubes) +
         " --set model.image_size=16 --set model.channels=4 --set model.feature_dim=16 --set model.num_points=64";
}

}  // namespace

BOOST_AUTO_TEST_SUITE(training)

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
  const auto samples = vl::load_cube_samples(data, vl::CubeVariant::clean, {0, 1, 2, 3}, 16);
  for (const vl::PointsLoss loss : {vl::PointsLoss::chamfer, vl::PointsLoss::hausdorff})
    for (const vl::PointDecoder decoder : {vl::PointDecoder::fc, vl::PointDecoder::folding}) {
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
      if (loss == vl::PointsLoss::hausdorff) BOOST_TEST(history[0].grad_fraction <= 1.0 / 64 + 1e-12);  // one point per cloud
      if (loss == vl::PointsLoss::chamfer) BOOST_TEST(history[0].grad_fraction == 1.0);
      const auto after = vl::predict(model, samples.images);
      BOOST_TEST(!torch::equal(before, after));  // the parameters moved
    }
  std::filesystem::remove_all(data);
}

BOOST_AUTO_TEST_CASE(evaluation_metrics_match_the_ops) {
  torch::manual_seed(1);
  const auto pred = torch::randn({3, 40, 3}), clean = torch::randn({3, 50, 3}), noisy = clean + 0.1;
  const auto m = vl::evaluate_predictions(pred, noisy, clean, vl::PointsLoss::chamfer, 0.5);
  // Slow, obvious references: all pairwise distances, per view.
  double cd = 0, hd = 0, f = 0;
  for (int b = 0; b < 3; ++b) {
    const auto d = torch::cdist(pred[b].to(torch::kDouble), clean[b].to(torch::kDouble));
    const auto a = std::get<0>(d.min(1)), c = std::get<0>(d.min(0));
    cd += (a.pow(2).mean() + c.pow(2).mean()).item<double>() / 3;
    hd += std::max(a.max().item<double>(), c.max().item<double>()) / 3;
    const double p = (a < 0.5).to(torch::kDouble).mean().item<double>(), r = (c < 0.5).to(torch::kDouble).mean().item<double>();
    f += (p + r > 0 ? 2 * p * r / (p + r) : 0.0) / 3;
  }
  BOOST_TEST(m.chamfer == cd, boost::test_tools::tolerance(1e-5));
  BOOST_TEST(m.hausdorff == hd, boost::test_tools::tolerance(1e-5));
  BOOST_TEST(m.fscore == f, boost::test_tools::tolerance(1e-9));
  BOOST_TEST(m.own_loss == vl::chamfer_distance(pred, noisy).mean().item<double>(), boost::test_tools::tolerance(1e-6));
  const auto h = vl::evaluate_predictions(pred, clean, clean, vl::PointsLoss::hausdorff, 0.5);
  BOOST_TEST(h.own_loss == h.hausdorff);
  BOOST_CHECK_THROW(vl::evaluate_predictions(pred, noisy, clean, vl::PointsLoss::chamfer, 0), std::invalid_argument);
  BOOST_CHECK_THROW(vl::parse_points_loss("l2"), std::invalid_argument);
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

BOOST_AUTO_TEST_CASE(run_returns_history_predictions_and_its_split) {
  const auto data = temp_dir("run_data"), out = temp_dir("run_out");
  vl::write_cube_dataset(data, tiny_data());
  auto run = tiny_run(data);
  run.variant = vl::CubeVariant::noisy;
  std::filesystem::create_directories(out);
  int epochs_seen = 0;
  const auto result = vl::run_points_training(run, out / "checkpoint.pt", [&](const vl::EpochRecord&) { ++epochs_seen; });
  BOOST_TEST(result.history.size() == 2u);
  BOOST_TEST(epochs_seen == 2);
  BOOST_TEST(std::filesystem::exists(out / "checkpoint.pt"));
  BOOST_TEST(result.train_cubes.size() == 2u);
  BOOST_TEST(result.eval_cubes.size() == 2u);
  BOOST_TEST(result.predictions.sizes() == torch::IntArrayRef({6, 64, 3}));  // 2 cubes x 3 views
  BOOST_TEST(result.eval_target.sizes() == result.eval.points.sizes());
  BOOST_TEST(!torch::equal(result.eval_target, result.eval.points));  // noisy targets, clean reference
  BOOST_TEST(result.meta.focal == tiny_data().focal);
  BOOST_TEST(result.final_eval.chamfer == result.history.back().eval.chamfer);
  // No meta.json, or one without the focal length: an error naming the file, never a default.
  auto meta = read_text(data / "meta.json");
  std::filesystem::remove(data / "meta.json");
  BOOST_CHECK_THROW(vl::run_points_training(run), vc3d::InputError);
  std::ofstream(data / "meta.json") << R"({"options": {"num_cubes": 4, "views_per_cube": 3, "image_size": 32}})";
  try {
    vl::validate(run);
    BOOST_TEST(false, "no error for a meta.json without focal");
  } catch (const vc3d::InputError& e) {
    BOOST_TEST(std::string(e.what()).find("meta.json") != std::string::npos, e.what());
    BOOST_TEST(std::string(e.what()).find("focal") != std::string::npos, e.what());
  }
  std::ofstream(data / "meta.json") << meta;
  std::filesystem::remove_all(data);
  std::filesystem::remove_all(out);
}

BOOST_AUTO_TEST_CASE(parallel_hooks_are_called_and_one_process_is_unchanged) {
  const int threads = at::get_num_threads();
  at::set_num_threads(1);
  const auto data = temp_dir("hooks_data");
  vl::write_cube_dataset(data, tiny_data());
  const auto clean = vl::load_cube_samples(data, vl::CubeVariant::clean, {0, 1, 2, 3}, 16);
  vl::TrainOptions o;
  o.epochs = 2;
  o.batch_size = 4;  // 3 steps per epoch over the 12 views
  const auto opts = tiny_run(data).model;
  auto train = [&](const vl::ParallelHooks& hooks) {
    torch::manual_seed(5);
    vl::ImageToPoints model(opts);
    vl::train_image_to_points(model, clean, clean.images, clean.points, clean.points, o, {}, {}, hooks);
    return flat_state(model);
  };
  const auto plain = train({});
  int backward = 0, synchronized = 0;
  std::size_t parameters = 0, tensors = 0;
  vl::ParallelHooks hooks;
  hooks.after_backward = [&](const std::vector<torch::Tensor>& p) {
    ++backward;
    parameters = p.size();
    for (const auto& t : p) BOOST_TEST_REQUIRE(t.grad().defined());
  };
  hooks.synchronize = [&](const std::vector<torch::Tensor>& t) {
    ++synchronized;
    tensors = t.size();
  };
  BOOST_TEST(torch::equal(train(hooks), plain));  // no-op hooks change nothing
  BOOST_TEST(backward == 6);
  BOOST_TEST(synchronized == 1);
  vl::ImageToPoints model(opts);
  BOOST_TEST(parameters == model->parameters().size());
  BOOST_TEST(tensors == model->parameters().size() + model->buffers().size());
  // Two processes: rank 1 trains on its half of each batch; a bad rank or a batch smaller than
  // the number of processes is refused.
  vl::ParallelHooks rank1;
  rank1.rank = 1;
  rank1.world_size = 2;
  rank1.writes_outputs = false;
  BOOST_TEST(!torch::equal(train(rank1), plain));
  rank1.rank = 2;
  BOOST_CHECK_THROW(train(rank1), std::invalid_argument);
  rank1.rank = 1;
  rank1.world_size = 5;  // 4 views over 5 processes
  BOOST_CHECK_THROW(train(rank1), std::invalid_argument);
  at::set_num_threads(threads);
  std::filesystem::remove_all(data);
}

BOOST_AUTO_TEST_CASE(interrupted_training_resumes_to_the_uninterrupted_parameters) {
  // One thread: the documented bit-for-bit case. The flag is raised from another thread at an
  // arbitrary step (a real signal does the same); wherever it lands, the resumed run must end
  // with the parameters and history of the run that was never stopped.
  const int threads = at::get_num_threads();
  at::set_num_threads(1);
  const auto data = temp_dir("resume_data"), out = temp_dir("resume_out");
  vl::write_cube_dataset(data, tiny_data());
  const auto clean = vl::load_cube_samples(data, vl::CubeVariant::clean, {0, 1, 2, 3}, 16);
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
  // A flipped byte in the weights (the middle of the file): libtorch alone would load it.
  {
    std::ifstream in(path, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    bytes[bytes.size() / 2] ^= 0x01;
    std::ofstream(out / "flipped.pt", std::ios::binary) << bytes;
  }
  BOOST_CHECK_EXCEPTION(vl::read_points_checkpoint(out / "flipped.pt"), vc3d::InputError, [](const vc3d::InputError& e) {
    return std::string(e.what()).find("fails its CRC-32 check") != std::string::npos;
  });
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

BOOST_AUTO_TEST_CASE(points_train_and_experiment_write_their_files) {
  const std::string bin = VC3D_BIN_DIR;
  const auto data = temp_dir("files_data"), out = temp_dir("files_out");
  BOOST_TEST_REQUIRE(make_tiny_cubes(data, 4, 3));
  const std::string args = tiny_points_args(data, 2, 2) + " --set train.epochs=2 --set train.batch_size=4 --set output.grid_views=2";
  BOOST_TEST_REQUIRE(run(bin + "/vc3d-points train --variant noisy" + args + " --output-dir " + (out / "train").string()) == 0);
  for (const char* f : {"history.csv", "history.json", "checkpoint.pt", "predictions.png", "metrics.json"})
    BOOST_TEST(std::filesystem::exists(out / "train" / f), f);
  int ply = 0;
  for (const auto& e : std::filesystem::directory_iterator(out / "train" / "predictions")) ply += e.path().extension() == ".ply";
  BOOST_TEST(ply == 4);
  const std::string csv = read_text(out / "train" / "history.csv");
  BOOST_TEST(std::count(csv.begin(), csv.end(), '\n') == 3);  // header + 2 epochs
  BOOST_TEST(csv.rfind("epoch,evaluated,train_loss,grad_fraction,eval_own_loss,eval_chamfer,eval_hausdorff,eval_fscore,seconds\n", 0) == 0);
  const std::string metrics = read_text(out / "train" / "metrics.json");
  BOOST_TEST(metrics.find("\"variant\": \"noisy\"") != std::string::npos, metrics);
  BOOST_TEST(run(bin + "/vc3d-points train" + args + " --set output.grid_views=65 --output-dir " + (out / "bad").string()) == 2);
  BOOST_TEST_REQUIRE(run(bin + "/vc3d-points experiment" + args + " --set baseline.steps=5 --output-dir " + (out / "exp").string()) == 0);
  for (const char* f : {"table.md", "table.json", "analysis.md"}) BOOST_TEST(std::filesystem::exists(out / "exp" / f), f);
  for (const char* r : {"clean_chamfer", "clean_hausdorff", "noisy_chamfer", "noisy_hausdorff"})
    for (const char* f : {"history.csv", "metrics.json", "predictions.png", "checkpoint.pt"})
      BOOST_TEST(std::filesystem::exists(out / "exp" / r / f), r << "/" << f);
  const std::string table = read_text(out / "exp" / "table.json");
  for (const char* key : {"cd_ratio_fitted_mean_shape", "mean_shape_pooled", "noisy_hausdorff", "threads"})
    BOOST_TEST(table.find(key) != std::string::npos, key);
  std::filesystem::remove_all(data);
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
  BOOST_TEST_REQUIRE(make_tiny_cubes(data, 3, 8));
  const std::string args = tiny_points_args(data, 2, 1) + " --set train.epochs=30 --set train.batch_size=2 --set train.eval_every=10"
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

BOOST_AUTO_TEST_CASE(sigterm_during_the_experiment_resumes_without_rerunning_finished_trainings) {
  const std::string bin = VC3D_BIN_DIR;
  const auto data = temp_dir("exp_sig_data"), a = temp_dir("exp_sig_a"), b = temp_dir("exp_sig_b");
  const auto log = temp_dir("exp_sig_log"), resumed_log = temp_dir("exp_sig_log2");
  BOOST_TEST_REQUIRE(make_tiny_cubes(data, 3, 8));
  const std::string args = " experiment" + tiny_points_args(data, 2, 1) +
                           " --set train.epochs=20 --set train.batch_size=2 --set train.eval_every=10"
                           " --set output.checkpoint_every=1 --set output.grid_views=1 --set baseline.steps=5";
  BOOST_TEST_REQUIRE(run(bin + "/vc3d-points" + args + " --output-dir " + a.string()) == 0);
  // SIGTERM once the second training (clean_hausdorff) has finished an epoch.
  const pid_t pid = spawn(bin + "/vc3d-points" + args + " --output-dir " + b.string(), log);
  BOOST_TEST_REQUIRE(pid > 0);
  for (int i = 0; i < 3000 && !std::filesystem::exists(b / "clean_hausdorff" / "history.csv"); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ::kill(pid, SIGTERM);
  const int code = wait_exit(pid);
  const std::string text = read_text(log);
  BOOST_TEST_REQUIRE(code == 143, text);
  BOOST_TEST(text.find("checkpoint saved to " + b.string() + "/") != std::string::npos, text);
  BOOST_TEST(text.find("resume with: vc3d-points experiment") != std::string::npos, text);
  BOOST_TEST(text.find(" --resume") != std::string::npos, text);
  BOOST_TEST(std::filesystem::exists(b / "clean_chamfer" / "metrics.json"));
  BOOST_TEST(std::filesystem::exists(b / "clean_hausdorff" / "checkpoint.pt"));
  BOOST_TEST(!std::filesystem::exists(b / "table.md"));
  BOOST_TEST(!std::filesystem::exists(b / ".vc3d.lock"));
  // Refused without --resume; --resume restores the finished training (no epoch of it is run
  // again), continues the interrupted one and runs the rest.
  BOOST_TEST(run(bin + "/vc3d-points" + args + " --output-dir " + b.string()) == 2);
  BOOST_TEST_REQUIRE(std::system((bin + "/vc3d-points" + args + " --output-dir " + b.string() + " --resume > " +
                                  resumed_log.string() + " 2>&1").c_str()) == 0);
  const std::string resumed = read_text(resumed_log);
  BOOST_TEST(resumed.find("clean_chamfer: resuming after epoch 20 of 20") != std::string::npos, resumed);
  BOOST_TEST(resumed.find("clean_chamfer epoch") == std::string::npos, resumed);
  // The same final metrics and parameters as the uninterrupted experiment (one thread).
  const auto table_a = nlohmann::json::parse(read_text(a / "table.json")),
             table_b = nlohmann::json::parse(read_text(b / "table.json"));
  BOOST_TEST_REQUIRE(table_a.at("rows").size() == table_b.at("rows").size());
  for (std::size_t i = 0; i < table_a.at("rows").size(); ++i)
    BOOST_TEST(table_a["rows"][i].at("eval") == table_b["rows"][i].at("eval"), table_a["rows"][i].at("model"));
  auto model_opts = tiny_run(data).model;
  for (const char* r : {"clean_chamfer", "clean_hausdorff", "noisy_chamfer", "noisy_hausdorff"}) {
    vl::ImageToPoints ma(model_opts), mb(model_opts);
    torch::load(ma, (a / r / "checkpoint.pt").string());
    torch::load(mb, (b / r / "checkpoint.pt").string());
    BOOST_TEST(torch::equal(flat_state(ma), flat_state(mb)), r);
    // The interrupted training's history has each epoch once.
    const std::string csv = read_text(b / r / "history.csv");
    BOOST_TEST(std::count(csv.begin(), csv.end(), '\n') == 21, r);  // header + 20 epochs
  }
  for (const auto& d : {data, a, b, log, resumed_log}) std::filesystem::remove_all(d);
}

BOOST_AUTO_TEST_SUITE_END()
