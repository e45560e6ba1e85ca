// Training on a fixture rendered with the project's renderer: a two-step smoke test of both
// recipes (configs/nerf_lego.yaml, configs/nerf_lego_fast.yaml), resume equivalence, checkpoint
// errors, and the tool's exit codes on bad input.
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <thread>

#include <sys/wait.h>
#include <unistd.h>

#include <boost/test/unit_test.hpp>
#include <omp.h>

#include "compare_tensor.h"
#include "config.h"
#include "fixture.h"
#include "nerf_recipe.h"
#include "test_files.h"
#include "test_process.h"
#include "vc3d/common/input_error.h"
#include "vc3d/common/interrupt.h"
#include "vc3d/rendering/nerf.h"

namespace rn = vc3d::rendering::nerf;
namespace fs = std::filesystem;
using vc3d::testing::TempDir;

namespace {

using vc3d::testing::read_text;
using vc3d::testing::spawn;
using vc3d::testing::wait_exit;

struct Fixture {
  TempDir dir{"vc3d_nerf_fixture"};
  Fixture() {
    vc3d::testing::write_box_fixture(dir.path, "train", 6, 24);
    vc3d::testing::write_box_fixture(dir.path, "test", 2, 24, 0.4);
  }
};

// A shipped recipe shrunk for a test: 24x24 images, small batches.
vc3d::tools::nerf::NerfRecipe small_recipe(const std::string& name) {
  auto config = vc3d::tools::Config::from_file(fs::path(VC3D_SOURCE_DIR) / "configs" / name);
  config.set("data.image_size=[24, 24]");
  config.set("training.batch_size=64");
  if (name == "nerf_lego.yaml") {
    config.set("sampler.n_pts_per_ray=16");
  } else {
    config.set("implicit_function.log2_table_size=10");
    config.set("implicit_function.max_resolution=32");
    config.set("implicit_function.aabb=[-1, -1, -1, 1, 1, 1]");
    config.set("occupancy.resolution=16");
  }
  return vc3d::tools::nerf::read_recipe(config);
}

std::unique_ptr<rn::NerfTrainer> make_trainer(const vc3d::tools::nerf::NerfRecipe& r,
                                              const rn::BlenderSplit& train) {
  torch::manual_seed(r.seed);
  auto [o, d] = rn::split_rays(train);
  return std::make_unique<rn::NerfTrainer>(rn::make_field(r.field), r.sampler, r.occupancy, r.train,
                                           train.images.reshape({-1, 3}), o, d,
                                           vc3d::tools::nerf::background_tensor(r));
}

torch::Tensor flat_parameters(rn::RadianceField& f) {
  std::vector<torch::Tensor> p;
  for (const auto& t : f.parameters()) p.push_back(t.detach().flatten());
  return torch::cat(p);
}

}  // namespace

BOOST_AUTO_TEST_SUITE(training)

BOOST_AUTO_TEST_CASE(two_steps_of_both_recipes_learn) {
  Fixture fx;
  for (const std::string name : {"nerf_lego.yaml", "nerf_lego_fast.yaml"}) {
    BOOST_TEST_CONTEXT(name) {
      const auto r = small_recipe(name);
      rn::BlenderOptions o = r.data;
      const auto train = rn::load_blender_split(fx.dir.path, "train", o);
      auto trainer = make_trainer(r, train);
      const auto before = flat_parameters(trainer->field()).clone();
      const auto s0 = trainer->step();
      const auto s1 = trainer->step();
      BOOST_TEST(std::isfinite(s0.loss));
      BOOST_TEST(std::isfinite(s1.loss));
      BOOST_TEST(s1.n_samples > 0);
      BOOST_TEST(trainer->steps_done() == 2);
      BOOST_TEST(!torch::equal(before, flat_parameters(trainer->field())));
      // Rendering a test view works and gives an image in [0, 1].
      const auto test = rn::load_blender_split(fx.dir.path, "test", o);
      auto [to, td] = rn::split_rays(test);
      const auto img = rn::render_rays_chunked(trainer->field(), to, td, r.sampler, trainer->grid(),
                                               vc3d::tools::nerf::background_tensor(r), 256);
      BOOST_TEST(img.rgb.size(0) == 2 * 24 * 24);
      BOOST_TEST(img.rgb.min().item<float>() >= 0.0f);
      BOOST_TEST(img.rgb.max().item<float>() <= 1.0f);
    }
  }
}

BOOST_AUTO_TEST_CASE(fast_field_fits_the_fixture) {
  // 150 steps on the fixture must beat the trivial predictor (the background) clearly.
  Fixture fx;
  const auto r = small_recipe("nerf_lego_fast.yaml");
  const auto train = rn::load_blender_split(fx.dir.path, "train", r.data);
  auto trainer = make_trainer(r, train);
  double loss = 0;
  for (int i = 0; i < 150; ++i) loss = trainer->step().loss;
  const double trivial = train.images.pow(2).mean().item<double>();  // black background
  BOOST_TEST(loss < 0.3 * trivial, "loss " << loss << " vs background-only " << trivial);
}

BOOST_AUTO_TEST_CASE(a_process_of_a_parallel_run_reports_its_grid_and_sync_time) {
  // Rank 1 of 2 evaluates half of the refreshed cells; without the hook that sums them it would
  // keep a grid of its half, so it refuses to step.
  Fixture fx;
  auto r = small_recipe("nerf_lego_fast.yaml");
  r.train.rank = 1;
  r.train.world_size = 2;
  const auto train = rn::load_blender_split(fx.dir.path, "train", r.data);
  auto trainer = make_trainer(r, train);
  BOOST_CHECK_THROW(trainer->step(), std::logic_error);
  int sums = 0, syncs = 0;
  trainer->set_step_hooks({[&](const std::vector<torch::Tensor>&) { ++syncs; },
                           [&](torch::Tensor& d) { ++sums; d.mul_(2); }});
  const rn::StepStats s = trainer->step();  // step 0 refreshes the grid (warm-up: every cell)
  BOOST_TEST(sums == 1);
  BOOST_TEST(syncs == 1);
  BOOST_TEST(s.n_rays == 32);
  BOOST_TEST(s.grid_seconds > 0);
  BOOST_TEST(s.sync_seconds >= 0);
  BOOST_TEST(s.grid_seconds + s.sync_seconds <= s.seconds);
  const auto s1 = trainer->step();  // no refresh at step 1
  BOOST_TEST(s1.grid_seconds == 0);
  BOOST_TEST(sums == 1);
}

BOOST_AUTO_TEST_CASE(resume_gives_the_uninterrupted_result) {
  Fixture fx;
  torch::set_num_threads(1);  // atomic float adds in other orders would differ in the last bits
  omp_set_num_threads(1);
  for (const std::string name : {"nerf_lego_fast.yaml", "nerf_lego.yaml"}) {
    BOOST_TEST_CONTEXT(name) {
      const auto r = small_recipe(name);
      const auto train = rn::load_blender_split(fx.dir.path, "train", r.data);
      auto straight = make_trainer(r, train);
      for (int i = 0; i < 20; ++i) straight->step();
      auto first = make_trainer(r, train);
      for (int i = 0; i < 10; ++i) first->step();
      const fs::path ckpt = fx.dir.path / ("resume_" + name + ".pt");
      first->save_checkpoint(ckpt);
      torch::manual_seed(999);  // a different initialisation, overwritten by the checkpoint
      auto [o, d] = rn::split_rays(train);
      rn::NerfTrainer resumed(rn::make_field(r.field), r.sampler, r.occupancy, r.train,
                              train.images.reshape({-1, 3}), o, d,
                              vc3d::tools::nerf::background_tensor(r));
      resumed.load_checkpoint(ckpt);
      BOOST_TEST(resumed.steps_done() == 10);
      for (int i = 0; i < 10; ++i) resumed.step();
      BOOST_TEST(torch::equal(flat_parameters(straight->field()), flat_parameters(resumed.field())));
      if (straight->grid()) BOOST_TEST(torch::equal(straight->grid()->occupied(), resumed.grid()->occupied()));
    }
  }
  torch::set_num_threads(2);
  omp_set_num_threads(2);
}

// The library's loop (run_training): progress every log_every steps and at the last, validation
// on its steps, checkpoint.pt every checkpoint_every steps and at the end; a signal stops it
// after the step in which it arrived, with the checkpoint written, and the loop resumed from
// that checkpoint reaches the uninterrupted run's parameters bit for bit (one thread).
BOOST_AUTO_TEST_CASE(training_loop_reports_checkpoints_and_resumes_after_a_signal) {
  Fixture fx;
  torch::set_num_threads(1);
  omp_set_num_threads(1);
  auto r = small_recipe("nerf_lego_fast.yaml");
  r.train.max_steps = 12;
  const auto train = rn::load_blender_split(fx.dir.path, "train", r.data);
  const auto test = rn::load_blender_split(fx.dir.path, "test", r.data);
  rn::TrainingLoopOptions loop;
  loop.log_every = 4;
  loop.validate_every = 8;
  loop.checkpoint_every = 5;
  TempDir whole_dir{"vc3d_loop_whole"}, cut_dir{"vc3d_loop_cut"};

  auto straight = make_trainer(r, train);
  std::vector<std::int64_t> reported, validated, checkpoints;
  rn::TrainingHooks hooks;
  hooks.on_progress = [&](const rn::TrainingProgress& p) {
    reported.push_back(p.step);
    if (p.val_psnr) validated.push_back(p.step);
  };
  hooks.on_checkpoint = [&](const fs::path&) { checkpoints.push_back(straight->steps_done()); };
  const auto whole = rn::run_training(*straight, whole_dir.path, loop, &test, hooks);
  BOOST_TEST(whole.steps == 12);
  BOOST_TEST(!whole.interrupted);
  BOOST_TEST(std::isfinite(whole.final_val_psnr));
  BOOST_TEST(reported == std::vector<std::int64_t>({4, 8, 12}), boost::test_tools::per_element());
  BOOST_TEST(validated == std::vector<std::int64_t>({8}), boost::test_tools::per_element());
  BOOST_TEST(checkpoints == std::vector<std::int64_t>({5, 10, 12}), boost::test_tools::per_element());

  auto first = make_trainer(r, train);
  rn::TrainingHooks stop;
  stop.on_progress = [&](const rn::TrainingProgress& p) {
    if (p.step == 4) vc3d::request_interrupt(SIGTERM);
  };
  const auto cut = rn::run_training(*first, cut_dir.path, loop, nullptr, stop);
  vc3d::clear_interrupt();
  BOOST_TEST(cut.interrupted);
  BOOST_TEST(cut.steps == 4);
  BOOST_TEST(std::isnan(cut.final_val_psnr));
  auto resumed = make_trainer(r, train);
  resumed->load_checkpoint(cut_dir.path / "checkpoint.pt");
  BOOST_TEST(resumed->steps_done() == 4);
  const auto rest = rn::run_training(*resumed, cut_dir.path, loop);
  BOOST_TEST(rest.steps == 12);
  BOOST_TEST(torch::equal(flat_parameters(straight->field()), flat_parameters(resumed->field())));
  loop.log_every = 0;
  BOOST_CHECK_THROW(rn::run_training(*resumed, cut_dir.path, loop), std::invalid_argument);
  torch::set_num_threads(2);
  omp_set_num_threads(2);
}

BOOST_AUTO_TEST_CASE(corrupt_or_mismatched_checkpoints_are_clear_errors) {
  Fixture fx;
  const auto r = small_recipe("nerf_lego_fast.yaml");
  const auto train = rn::load_blender_split(fx.dir.path, "train", r.data);
  auto trainer = make_trainer(r, train);
  trainer->step();
  const fs::path good = fx.dir.path / "good.pt", weights = fx.dir.path / "weights.pt";
  trainer->save_checkpoint(good);
  trainer->save_weights(weights);
  auto field = rn::make_field(r.field);
  rn::OccupancyGrid grid(*r.occupancy);
  BOOST_TEST(rn::load_field_checkpoint(weights, *field, &grid) == 1);
  BOOST_TEST(torch::equal(flat_parameters(*field), flat_parameters(trainer->field())));
  // Truncated file, garbage file, missing file.
  {
    std::ifstream in(good, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::ofstream(fx.dir.path / "truncated.pt", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
    std::ofstream(fx.dir.path / "garbage.pt", std::ios::binary) << "not a checkpoint at all";
  }
  for (const char* bad : {"truncated.pt", "garbage.pt", "missing.pt"}) {
    BOOST_TEST_CONTEXT(bad) {
      BOOST_CHECK_THROW(trainer->load_checkpoint(fx.dir.path / bad), std::runtime_error);
      BOOST_CHECK_THROW(rn::load_field_checkpoint(fx.dir.path / bad, *field, &grid), std::runtime_error);
    }
  }
  // Another architecture: the error names both.
  auto other = r.field;
  other.grid.hidden_width = 16;
  auto wrong = rn::make_field(other);
  BOOST_CHECK_EXCEPTION(rn::load_field_checkpoint(good, *wrong, nullptr), std::runtime_error,
                        [](const std::runtime_error& e) { return std::string(e.what()).find("config asks for") != std::string::npos; });
}

// fuzz_checkpoint's find (tests/fuzz/regressions/checkpoint_torchscript_segv.pt): its seed with
// one byte changed in a TorchScript code record and one in a central directory name made
// libtorch 1.13 segfault in ScriptTypeParser::parseClassConstant. vc3d's archive check refuses
// it before libtorch parses anything: for the renamed record, and, with that name repaired, for
// the code record's CRC-32.
// A zip archive with no records: libtorch 1.13's reader threw from its constructor and leaked
// the zip state it had allocated (LeakSanitizer, fuzz_checkpoint).
BOOST_AUTO_TEST_CASE(fuzz_regression_archive_libtorch_refuses_after_opening_is_an_input_error) {
  const fs::path found = fs::path(VC3D_SOURCE_DIR) / "tests" / "fuzz" / "regressions" / "checkpoint_no_records_leak.pt";
  auto field = rn::make_field(small_recipe("nerf_lego_fast.yaml").field);
  try {
    rn::load_field_checkpoint(found, *field, nullptr);
    BOOST_FAIL("expected vc3d::InputError");
  } catch (const vc3d::InputError& e) {
    BOOST_TEST(std::string(e.what()) == found.string() + ": a zip archive with no records; expected a PyTorch archive "
                                                         "(its records in one folder, with a version record)");
  }
  // The seed checkpoint with flag bit 5 (patched data) on records, the version among them:
  // libtorch's reader refused it in the same place.
  const fs::path patched = found.parent_path() / "checkpoint_patched_version_leak.pt";
  try {
    rn::load_field_checkpoint(patched, *field, nullptr);
    BOOST_FAIL("expected vc3d::InputError");
  } catch (const vc3d::InputError& e) {
    BOOST_TEST(std::string(e.what()).find("' holds patched data (flag bit 5), not supported") != std::string::npos,
               e.what());
  }
}

BOOST_AUTO_TEST_CASE(fuzz_regression_damaged_torchscript_is_an_input_error) {
  TempDir dir("vc3d_nerf_fuzz_regression");
  const fs::path found = fs::path(VC3D_SOURCE_DIR) / "tests" / "fuzz" / "regressions" / "checkpoint_torchscript_segv.pt";
  auto field = rn::make_field(small_recipe("nerf_lego_fast.yaml").field);
  auto error = [&](const fs::path& p) -> std::string {
    try {
      rn::load_field_checkpoint(p, *field, nullptr);
    } catch (const vc3d::InputError& e) {
      return e.what();
    } catch (const std::exception& e) {
      return std::string("not an InputError: ") + e.what();
    }
    return "no exception";
  };
  const std::string archive = ".small_grid_field.tmp16523-0/";
  const std::string as_found = error(found);
  BOOST_TEST(as_found.rfind(found.string() + ": record '" + archive + ";ata/2' is named '" + archive +
                            "data/2' in its local header", 0) == 0, as_found);
  std::ifstream in(found, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  const auto at = bytes.rfind("/;ata/2");
  BOOST_TEST_REQUIRE(at != std::string::npos);
  bytes[at + 1] = 'd';
  const fs::path repaired = dir.path / "repaired.pt";
  std::ofstream(repaired, std::ios::binary) << bytes;
  const std::string crc = error(repaired);
  BOOST_TEST(crc == repaired.string() + ": record '" + archive +
                        "code/__torch__/___torch_mangle_7.py' fails its CRC-32 check (the file is damaged)", crc);
}

BOOST_AUTO_TEST_CASE(tool_exits_2_on_bad_input) {
  TempDir dir("vc3d_nerf_tool");
  const std::string tool = std::string(VC3D_BIN_DIR) + "/vc3d-nerf";
  const std::string config = std::string(VC3D_SOURCE_DIR) + "/configs/nerf_lego_fast.yaml";
  auto run = [&](const std::string& args) {
    const int status = std::system((tool + " " + args + " 2>/dev/null").c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  const std::string out = (dir.path / "out").string();
  BOOST_TEST(run("train --config " + config + " --data " + (dir.path / "nodata").string() + " --output-dir " + out) == 2);
  BOOST_TEST(run("train --config " + config + " --data " + dir.path.string() + " --output-dir " + out + " --set training.bogus=1") == 2);
  std::ofstream(dir.path / "bad.pt") << "garbage";
  BOOST_TEST(run("render --config " + config + " --checkpoint " + (dir.path / "bad.pt").string() + " --output-dir " + out) == 2);
  BOOST_TEST(!fs::exists(dir.path / "out" / "render_nerf.gif"));
  BOOST_TEST(run("render --help") == 0);
}

BOOST_AUTO_TEST_CASE(sigterm_saves_a_checkpoint_and_resume_matches_an_uninterrupted_run) {
  Fixture fx;
  const std::string tool = std::string(VC3D_BIN_DIR) + "/vc3d-nerf";
  const std::string args = " train --config " + std::string(VC3D_SOURCE_DIR) + "/configs/nerf_lego_fast.yaml --data " +
                           fx.dir.path.string() +
                           " --threads 1 --set 'data.image_size=[24, 24]' --set training.batch_size=64"
                           " --set implicit_function.log2_table_size=10 --set implicit_function.max_resolution=32"
                           " --set 'implicit_function.aabb=[-1, -1, -1, 1, 1, 1]' --set occupancy.resolution=16"
                           " --set training.max_steps=400 --set training.checkpoint_interval=20"
                           " --set training.n_val_views=0 --set training.log_interval=10";
  const fs::path a = fx.dir.path / "a", b = fx.dir.path / "b", log = fx.dir.path / "log.txt";
  BOOST_TEST_REQUIRE(std::system((tool + args + " --output-dir " + a.string() + " 2>/dev/null").c_str()) == 0);
  const pid_t pid = spawn(tool + args + " --output-dir " + b.string(), log);
  BOOST_TEST_REQUIRE(pid > 0);
  for (int i = 0; i < 3000 && !fs::exists(b / "checkpoint.pt"); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ::kill(pid, SIGTERM);
  const int code = wait_exit(pid);
  const std::string text = read_text(log);
  BOOST_TEST(code == 143, text);
  BOOST_TEST(text.find("interrupted by SIGTERM at step") != std::string::npos, text);
  BOOST_TEST(text.find("resume with: vc3d-nerf train") != std::string::npos, text);
  BOOST_TEST(!fs::exists(b / "weights.pt"));
  BOOST_TEST(!fs::exists(b / ".vc3d.lock"));
  // Loadable, at a step short of the end.
  const auto r = small_recipe("nerf_lego_fast.yaml");
  auto field = rn::make_field(r.field);
  rn::OccupancyGrid grid(*r.occupancy);
  const std::int64_t stopped = rn::load_field_checkpoint(b / "checkpoint.pt", *field, &grid);
  BOOST_TEST(stopped >= 20);
  BOOST_TEST(stopped < 400);
  // A second run into it is refused (an existing run); --resume continues it to the same end.
  BOOST_TEST(std::system((tool + args + " --output-dir " + b.string() + " 2>/dev/null").c_str()) != 0);
  BOOST_TEST_REQUIRE(std::system((tool + args + " --output-dir " + b.string() + " --resume 2>/dev/null").c_str()) == 0);
  auto fa = rn::make_field(r.field), fb = rn::make_field(r.field);
  rn::OccupancyGrid ga(*r.occupancy), gb(*r.occupancy);
  BOOST_TEST(rn::load_field_checkpoint(a / "weights.pt", *fa, &ga) == 400);
  BOOST_TEST(rn::load_field_checkpoint(b / "weights.pt", *fb, &gb) == 400);
  BOOST_TEST(torch::equal(flat_parameters(*fa), flat_parameters(*fb)));
  BOOST_TEST(torch::equal(ga.occupied(), gb.occupied()));
}

BOOST_AUTO_TEST_CASE(errors_name_the_tool_and_failed_runs_write_nothing) {
  TempDir dir("vc3d_nerf_prefix");
  const std::string tool = std::string(VC3D_BIN_DIR) + "/vc3d-nerf";
  const std::string config = std::string(VC3D_SOURCE_DIR) + "/configs/nerf_lego_fast.yaml";
  const fs::path out = dir.path / "out", log = dir.path / "log.txt";
  for (const std::string& sub : {"evaluate --data " + (dir.path / "nodata").string(), "train --data " + (dir.path / "nodata").string(),
                                std::string("render --views -2"), std::string("train --data x --max-minutes -1")}) {
    const int status = std::system((tool + " " + sub + " --config " + config + " --output-dir " + out.string() + " 2> " + log.string()).c_str());
    BOOST_TEST((WIFEXITED(status) ? WEXITSTATUS(status) : -1) == 2, sub);
    std::string last = read_text(log);  // the error line: the last one, led by the tool's name
    while (!last.empty() && last.back() == '\n') last.pop_back();
    last = last.substr(last.rfind('\n') == std::string::npos ? 0 : last.rfind('\n') + 1);
    BOOST_TEST(last.rfind("vc3d-nerf: ", 0) == 0, last);
    BOOST_TEST(!fs::exists(out), sub);
  }
}

BOOST_AUTO_TEST_SUITE_END()
