// Memory estimates of NeRF training and rendering: samples per ray and parameter counts derived
// by hand, the shipped recipes within this machine's memory, the trainer refusing a batch over a
// fake limit, and vc3d-nerf train refusing a batch of 10^9 rays with one line and nothing written.
#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <sys/wait.h>

#include <boost/test/unit_test.hpp>

#include "config.h"
#include "fixture.h"
#include "nerf_recipe.h"
#include "test_files.h"
#include "vc3d/common/input_error.h"
#include "vc3d/rendering/nerf.h"

namespace rn = vc3d::rendering::nerf;
namespace fs = std::filesystem;
using vc3d::testing::TempDir;

namespace {

using vc3d::testing::read_text;
using Limit = vc3d::testing::MemoryLimit;

vc3d::tools::nerf::NerfRecipe shipped(const std::string& name) {
  auto config = vc3d::tools::Config::from_file(fs::path(VC3D_SOURCE_DIR) / "configs" / name);
  return vc3d::tools::nerf::read_recipe(config);
}

std::int64_t numel(rn::RadianceField& field) {
  std::int64_t n = 0;
  for (const auto& p : field.parameters()) n += p.numel();
  return n;
}

constexpr double kGiB = 1024.0 * 1024.0 * 1024.0;

}  // namespace

BOOST_AUTO_TEST_SUITE(memory_estimate)

BOOST_AUTO_TEST_CASE(samples_per_ray_are_the_samplers_maxima) {
  rn::NerfSamplerOptions s;
  s.n_pts_per_ray = 128;
  BOOST_TEST(rn::max_samples_per_ray(s) == 128);
  s.type = rn::SamplerType::hierarchical;
  s.n_importance = 64;
  BOOST_TEST(rn::max_samples_per_ray(s) == 192);
  // Occupancy: depth range [2, 6] at 0.02 is 200 steps, but a box of diagonal
  // sqrt(1.6^2 + 2.6^2 + 1.7^2) = 3.4903 holds ceil(174.5) + 1 = 176 of them.
  s.type = rn::SamplerType::occupancy;
  s.step_size = 0.02;
  s.aabb = {-0.8, -1.3, -0.5, 0.8, 1.3, 1.2};
  BOOST_TEST(rn::max_samples_per_ray(s) == 176);
  // A box larger than the depth range: the range decides, 4 / 0.02 + 1.
  s.aabb = {-5, -5, -5, 5, 5, 5};
  BOOST_TEST(rn::max_samples_per_ray(s) == 201);
}

BOOST_AUTO_TEST_CASE(parameter_counts_match_the_fields) {
  for (const char* name : {"nerf_lego.yaml", "nerf_lego_fast.yaml"}) {
    const auto r = shipped(name);
    auto field = rn::make_field(r.field);
    BOOST_TEST(rn::parameter_count(r.field) == numel(*field), name);
    // The estimate sees the built field as the options it was made from.
    const auto back = rn::field_options(*field);
    BOOST_REQUIRE(back.has_value());
    BOOST_TEST(rn::activation_floats_per_sample(*back) == rn::activation_floats_per_sample(r.field), name);
  }
}

BOOST_AUTO_TEST_CASE(costs_scale_with_the_field_and_the_rays) {
  const auto r = shipped("nerf_lego.yaml");
  // The measured cost belongs to the shipped field; a twice as wide trunk costs more per sample.
  auto wide = r.field;
  wide.harmonic.n_hidden_neurons_xyz = 256;
  BOOST_TEST(rn::bytes_per_sample(r.field, true) == 5939.0);
  BOOST_TEST(rn::bytes_per_sample(wide, true) > 1.8 * rn::bytes_per_sample(r.field, true));
  BOOST_TEST(rn::bytes_per_sample(r.field, false) < rn::bytes_per_sample(r.field, true));
  // Linear in the rays: 1024 more rays cost 1024 x 128 samples x 5939 bytes + their own 256 bytes.
  const auto a = rn::estimate_training_memory(r.field, r.sampler, r.occupancy, 1024);
  const auto b = rn::estimate_training_memory(r.field, r.sampler, r.occupancy, 2048);
  BOOST_TEST(b.bytes - a.bytes == 1024 * (128 * 5939 + 256));
  // Rendering holds min(chunk, rays) rays: a chunk larger than the image costs the image.
  const auto image = rn::estimate_render_memory(r.field, r.sampler, 1 << 20, 128 * 128);
  const auto exact = rn::estimate_render_memory(r.field, r.sampler, 128 * 128, 128 * 128);
  BOOST_TEST(image.bytes == exact.bytes);
}

BOOST_AUTO_TEST_CASE(shipped_recipes_fit_this_machine) {
  // configs/nerf_lego*.yaml, as vc3d-nerf train checks them: under 4 GiB (the measured peaks of
  // their training and evaluation are at most 1.4 GiB), so they pass on this 23 GiB machine.
  for (const char* name : {"nerf_lego.yaml", "nerf_lego_fast.yaml"}) {
    const auto r = shipped(name);
    const auto step = rn::estimate_training_memory(r.field, r.sampler, r.occupancy, r.train.batch_size);
    const auto render = rn::estimate_render_memory(r.field, r.sampler, r.loop.render_chunk,
                                                   std::int64_t(r.data.width) * r.data.height);
    BOOST_TEST(double(step.bytes) < 4 * kGiB, name << ": " << step.detail);
    BOOST_TEST(double(render.bytes) < 4 * kGiB, name << ": " << render.detail);
    BOOST_CHECK_NO_THROW(vc3d::tools::nerf::require_training_memory(r));
  }
}

BOOST_AUTO_TEST_CASE(the_trainer_refuses_a_batch_over_the_limit) {
  TempDir dir("vc3d_nerf_memory");
  vc3d::testing::write_box_fixture(dir.path, "train", 2, 8);
  const rn::BlenderSplit train = rn::load_blender_split(dir.path, "train", rn::BlenderOptions{8, 8});
  auto [o, d] = rn::split_rays(train);
  auto r = shipped("nerf_lego.yaml");
  r.train.batch_size = 64;
  const auto pixels = train.images.reshape({-1, 3});
  // 64 rays x 128 samples x 5939 bytes is 46 MiB: refused under a 10 MB limit, with the option named.
  {
    Limit limit("10000000");
    BOOST_CHECK_EXCEPTION(
        rn::NerfTrainer(rn::make_field(r.field), r.sampler, r.occupancy, r.train, pixels, o, d, torch::zeros({3})),
        vc3d::InputError, [](const vc3d::InputError& e) {
          return std::string(e.what()).find("TrainOptions.batch_size = 64 needs about") == 0;
        });
  }
  BOOST_CHECK_NO_THROW(
      rn::NerfTrainer(rn::make_field(r.field), r.sampler, r.occupancy, r.train, pixels, o, d, torch::zeros({3})));
}

BOOST_AUTO_TEST_CASE(vc3d_nerf_refuses_a_billion_rays_before_writing) {
  TempDir dir("vc3d_nerf_billion");
  vc3d::testing::write_box_fixture(dir.path, "train", 2, 8);
  vc3d::testing::write_box_fixture(dir.path, "test", 1, 8);
  const fs::path out = dir.path / "out", log = dir.path / "log.txt";
  for (const char* config : {"nerf_lego_fast.yaml", "nerf_lego.yaml"}) {
    const std::string command = std::string(VC3D_BIN_DIR) + "/vc3d-nerf train --config " + VC3D_SOURCE_DIR +
                                "/configs/" + config + " --data " + dir.path.string() + " --output-dir " +
                                out.string() + " --set training.batch_size=1000000000 2> " + log.string();
    const int status = std::system(command.c_str());
    BOOST_TEST((WIFEXITED(status) ? WEXITSTATUS(status) : -1) == 2, config);
    const std::string text = read_text(log);
    BOOST_TEST(std::count(text.begin(), text.end(), '\n') == 1, text);  // one line, before any data is read
    BOOST_TEST(text.find("vc3d-nerf: training.batch_size = 1000000000 needs about ") == 0, text);
    BOOST_TEST(text.find(" GiB (") != std::string::npos, text);
    BOOST_TEST(!fs::exists(out), config);  // not even the folder
  }
  // A render chunk too large for a small limit is refused the same way by evaluate.
  const std::string command = std::string(VC3D_BIN_DIR) + "/vc3d-nerf evaluate --config " + VC3D_SOURCE_DIR +
                              "/configs/nerf_lego.yaml --data " + dir.path.string() + " --output-dir " + out.string() +
                              " --set renderer.chunk_size=4096 2> " + log.string();
  const int status = std::system(("VC3D_MEMORY_LIMIT_BYTES=100000000 " + command).c_str());
  BOOST_TEST((WIFEXITED(status) ? WEXITSTATUS(status) : -1) == 2);
  BOOST_TEST(read_text(log).find("renderer.chunk_size = 4096 needs about") != std::string::npos, read_text(log));
  BOOST_TEST(!fs::exists(out));
}

BOOST_AUTO_TEST_SUITE_END()
