// Per-image colour maps (appearance.h) and the trainer's sample budget: the map against a per-ray
// loop and its gradients against finite differences, the least-squares fit against a known map,
// identity maps changing nothing bit for bit, maps learnt from images of changed exposure, the
// sample budget's ray counts and their resume.
#include <boost/test/unit_test.hpp>

#include "compare_tensor.h"
#include "fixture.h"
#include "nerf_recipe.h"
#include "test_files.h"
#include "vc3d/common/input_error.h"
#include "vc3d/rendering/image_metrics.h"
#include "vc3d/rendering/nerf.h"

namespace rn = vc3d::rendering::nerf;
namespace fs = std::filesystem;
using vc3d::testing::TempDir;

namespace {

torch::Tensor random_maps(std::int64_t n, std::uint64_t seed, torch::Dtype dtype = torch::kFloat) {
  auto gen = at::detail::createCPUGenerator(seed);
  return (rn::identity_appearance(n) + 0.2 * torch::randn({n, 3, 4}, gen)).to(dtype);
}

// The small fast recipe of the training tests: 24x24 views of the box fixture.
vc3d::tools::nerf::NerfRecipe small_fast_recipe() {
  auto config = vc3d::tools::Config::from_file(fs::path(VC3D_SOURCE_DIR) / "configs" / "nerf_lego_fast.yaml");
  config.set("data.image_size=[24, 24]");
  config.set("training.batch_size=256");
  config.set("implicit_function.log2_table_size=10");
  config.set("implicit_function.max_resolution=32");
  config.set("implicit_function.aabb=[-1, -1, -1, 1, 1, 1]");
  config.set("occupancy.resolution=16");
  return vc3d::tools::nerf::read_recipe(config);
}

struct Views {
  TempDir dir{"vc3d_appearance_fixture"};
  rn::BlenderSplit train;
  explicit Views(const rn::BlenderOptions& o) {
    vc3d::testing::write_box_fixture(dir.path, "train", 6, 24);
    train = rn::load_blender_split(dir.path, "train", o);
  }
};

std::unique_ptr<rn::NerfTrainer> make_trainer(const vc3d::tools::nerf::NerfRecipe& r,
                                              const rn::BlenderSplit& train, const torch::Tensor& images) {
  torch::manual_seed(r.seed);
  auto [o, d] = rn::split_rays(train);
  const auto index = torch::arange(images.size(0), torch::kLong).repeat_interleave(images[0].numel() / 3);
  return std::make_unique<rn::NerfTrainer>(rn::make_field(r.field), r.sampler, r.occupancy, r.train,
                                           images.reshape({-1, 3}), o, d,
                                           vc3d::tools::nerf::background_tensor(r), index);
}

}  // namespace

BOOST_AUTO_TEST_SUITE(appearance)

BOOST_AUTO_TEST_CASE(maps_match_a_per_ray_loop_and_identity_changes_nothing) {
  auto gen = at::detail::createCPUGenerator(3);
  const auto rgb = torch::rand({7, 3}, gen);
  const auto maps = random_maps(7, 4);
  const auto out = rn::apply_appearance(rgb, maps);
  for (std::int64_t r = 0; r < 7; ++r) {
    const auto a = maps[r].narrow(1, 0, 3), b = maps[r].select(1, 3);
    const auto expected = a.mv(rgb[r]) + b;
    BOOST_TEST(torch::allclose(out[r], expected, 1e-6, 1e-6));
  }
  // One map for all rays equals that map repeated per ray.
  const auto shared = rn::apply_appearance(rgb, maps[2]);
  BOOST_TEST(torch::allclose(shared, rn::apply_appearance(rgb, maps[2].expand({7, 3, 4})), 1e-6, 1e-6));
  // An image (H, W, 3) with one map: its pixels mapped one by one, in the image's shape.
  const auto image = torch::rand({2, 4, 3}, gen);
  const auto mapped = rn::apply_appearance(image, maps[2]);
  BOOST_TEST(mapped.sizes() == image.sizes());
  BOOST_TEST(torch::allclose(mapped.reshape({-1, 3}), rn::apply_appearance(image.reshape({-1, 3}), maps[2]), 1e-6, 1e-6));
  // Identity maps, shared or per ray: the input bit for bit.
  BOOST_TEST(torch::equal(rn::apply_appearance(rgb, rn::identity_appearance(7)), rgb));
  BOOST_TEST(torch::equal(rn::apply_appearance(rgb, rn::identity_appearance(1)[0]), rgb));
  BOOST_CHECK_THROW(rn::apply_appearance(rgb, maps.narrow(0, 0, 6)), std::invalid_argument);
  BOOST_CHECK_THROW(rn::apply_appearance(rgb.narrow(1, 0, 2), maps), std::invalid_argument);
  BOOST_CHECK_THROW(rn::identity_appearance(0), std::invalid_argument);
  BOOST_TEST((rn::parse_appearance_model("affine") == rn::AppearanceModel::affine));
  BOOST_TEST(rn::to_string(rn::AppearanceModel::off) == "off");
  BOOST_CHECK_THROW(rn::parse_appearance_model("glo"), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(gradients_match_finite_differences) {
  auto gen = at::detail::createCPUGenerator(5);
  const auto rgb = torch::rand({5, 3}, gen).to(torch::kDouble).requires_grad_(true);
  const auto maps = random_maps(5, 6, torch::kDouble).requires_grad_(true);
  const auto weights = torch::randn({5, 3}, gen).to(torch::kDouble);
  const auto loss = [&](const torch::Tensor& c, const torch::Tensor& m) {
    return (rn::apply_appearance(c, m) * weights).sum();
  };
  loss(rgb, maps).backward();
  const double h = 1e-6;
  for (const auto& [x, grad] : {std::pair{rgb, rgb.grad()}, std::pair{maps, maps.grad()}}) {
    const auto flat = x.detach().flatten();
    for (std::int64_t i = 0; i < flat.numel(); ++i) {
      auto plus = flat.clone(), minus = flat.clone();
      plus[i] += h;
      minus[i] -= h;
      const bool is_rgb = x.dim() == 2;
      const double fp = is_rgb ? loss(plus.view(x.sizes()), maps.detach()).item<double>()
                               : loss(rgb.detach(), plus.view(x.sizes())).item<double>();
      const double fm = is_rgb ? loss(minus.view(x.sizes()), maps.detach()).item<double>()
                               : loss(rgb.detach(), minus.view(x.sizes())).item<double>();
      BOOST_TEST(grad.flatten()[i].item<double>() == (fp - fm) / (2 * h),
                 boost::test_tools::tolerance(1e-6));
    }
  }
}

BOOST_AUTO_TEST_CASE(the_fit_recovers_a_known_map_and_stays_finite_on_one_colour) {
  auto gen = at::detail::createCPUGenerator(8);
  const auto rendered = torch::rand({500, 3}, gen);
  const auto map = random_maps(1, 9)[0];
  const auto target = rn::apply_appearance(rendered, map);
  const auto fit = rn::fit_appearance(rendered, target, 0.0);
  BOOST_TEST(torch::allclose(fit, map, 1e-4, 1e-4), "fit " << fit << " map " << map);
  // With noise, the fit is the least-squares one: its residual is no larger than the true map's.
  const auto noisy = target + 0.01 * torch::randn({500, 3}, gen);
  const auto noisy_fit = rn::fit_appearance(rendered, noisy);
  const double r_fit = (rn::apply_appearance(rendered, noisy_fit) - noisy).pow(2).sum().item<double>();
  const double r_true = (target - noisy).pow(2).sum().item<double>();
  BOOST_TEST(r_fit <= r_true * (1 + 1e-6));
  // One colour everywhere (a sky, a wall) does not determine a map: the ridge keeps it finite and
  // the fitted map still reproduces the target colour.
  const auto flat = torch::full({50, 3}, 0.5f), grey = torch::full({50, 3}, 0.3f);
  const auto degenerate = rn::fit_appearance(flat, grey);
  BOOST_TEST(torch::isfinite(degenerate).all().item<bool>());
  BOOST_TEST(torch::allclose(rn::apply_appearance(flat, degenerate), grey, 1e-3, 1e-3));
  BOOST_CHECK_THROW(rn::fit_appearance(torch::zeros({0, 3}), torch::zeros({0, 3})), std::invalid_argument);
  BOOST_CHECK_THROW(rn::fit_appearance(rendered, target.narrow(0, 0, 10)), std::invalid_argument);
  // The mean map of identical maps is that map.
  BOOST_TEST(torch::allclose(rn::mean_appearance(map.unsqueeze(0).expand({4, 3, 4})), map));
}

BOOST_AUTO_TEST_CASE(a_view_is_scored_with_the_mean_map_without_it_and_by_halves) {
  auto gen = at::detail::createCPUGenerator(11);
  const auto render = torch::rand({12, 16, 3}, gen);
  const auto map = random_maps(1, 12)[0];
  const auto photo = rn::apply_appearance(render.reshape({-1, 3}), map).view({12, 16, 3});
  // The photograph is the render under another exposure: fitted on the left half, the map
  // predicts the right half exactly; without a map the score is the plain PSNR.
  const auto plain = rn::score_view(render, photo);
  BOOST_TEST(plain.psnr == vc3d::rendering::psnr(render, photo));
  BOOST_TEST(plain.psnr_no_map == plain.psnr);
  BOOST_TEST(plain.psnr_right_half == vc3d::rendering::psnr(render.narrow(1, 8, 8), photo.narrow(1, 8, 8)));
  BOOST_TEST(plain.psnr_right_half_fit_left > 60.0);
  const auto with_map = rn::score_view(render, photo, map);
  BOOST_TEST(with_map.psnr > 60.0);
  BOOST_TEST(with_map.psnr_no_map == plain.psnr);
  BOOST_CHECK_THROW(rn::score_view(render, photo.narrow(1, 0, 15)), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(identity_maps_train_like_no_maps_at_the_first_step) {
  auto r = small_fast_recipe();
  Views v(r.data);
  auto off = make_trainer(r, v.train, v.train.images);
  BOOST_TEST(!off->appearance().defined());
  BOOST_TEST(off->parameters().size() == off->field().parameters().size());
  r.train.appearance = rn::AppearanceModel::affine;
  r.train.appearance_regularization = 0;
  auto on = make_trainer(r, v.train, v.train.images);
  BOOST_TEST(on->appearance().sizes() == torch::IntArrayRef({6, 3, 4}));
  BOOST_TEST(on->parameters().size() == on->field().parameters().size() + 1);
  // The same draws, the same field, identity maps: the same loss bit for bit.
  BOOST_TEST(off->step().loss == on->step().loss);
  // affine without the image of each ray is refused.
  auto [o, d] = rn::split_rays(v.train);
  BOOST_CHECK_THROW(rn::NerfTrainer(rn::make_field(r.field), r.sampler, r.occupancy, r.train,
                                    v.train.images.reshape({-1, 3}), o, d, torch::zeros({3})),
                    std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(maps_learn_the_exposure_of_each_image) {
  // Images 1, 3, 5 darkened to 60%: after 200 steps their learnt gains have moved from 1
  // towards 0.6 of the others' (0.90 measured; the maps' mean is held at the identity, so the
  // dark ones fall and the bright ones rise), and the loss with maps ends lower than without.
  auto r = small_fast_recipe();
  Views v(r.data);
  auto images = v.train.images.clone();
  for (int i : {1, 3, 5}) images[i].mul_(0.6);
  auto off = make_trainer(r, v.train, images);
  r.train.appearance = rn::AppearanceModel::affine;
  auto on = make_trainer(r, v.train, images);
  double loss_off = 0, loss_on = 0;
  for (int i = 0; i < 200; ++i) {
    loss_off = off->step().loss;
    loss_on = on->step().loss;
  }
  BOOST_TEST(loss_on < 0.7 * loss_off, "with maps " << loss_on << ", without " << loss_off);
  // The box shows few colours, so a map is determined at them only: compare the maps at the
  // box's mean colour (a map's gain there), darkened images against the others.
  const auto lit = v.train.images[0].reshape({-1, 3});
  const auto box = lit.index_select(0, (lit.amax(1) > 0.05).nonzero().flatten()).mean(0, true);
  std::vector<double> gain;
  for (int i = 0; i < 6; ++i)
    gain.push_back(rn::apply_appearance(box, on->appearance().detach()[i]).sum().item<double>() /
                   box.sum().item<double>());
  const double dark = (gain[1] + gain[3] + gain[5]) / 3, bright = (gain[0] + gain[2] + gain[4]) / 3;
  BOOST_TEST(dark / bright < 0.93, "gains dark " << dark << " bright " << bright);
  BOOST_TEST(dark / bright > 0.45, "gains dark " << dark << " bright " << bright);
  // The gauge: the maps' mean stays at the identity.
  const auto drift = (rn::mean_appearance(on->appearance().detach()) - rn::identity_appearance(1)[0]).abs().max();
  BOOST_TEST(drift.item<double>() < 0.05, "mean map off the identity by " << drift.item<double>());
  // Saved with the weights and read back; a config without maps refuses such a checkpoint.
  TempDir dir("vc3d_appearance_ckpt");
  on->save_weights(dir.path / "w.pt");
  BOOST_TEST(torch::equal(rn::checkpoint_appearance(dir.path / "w.pt"), on->appearance().detach()));
  on->save_checkpoint(dir.path / "c.pt");
  off->save_checkpoint(dir.path / "off.pt");
  BOOST_TEST(!rn::checkpoint_appearance(dir.path / "off.pt").defined());
  BOOST_CHECK_THROW(off->load_checkpoint(dir.path / "c.pt"), vc3d::InputError);
  BOOST_CHECK_THROW(on->load_checkpoint(dir.path / "off.pt"), vc3d::InputError);
}

BOOST_AUTO_TEST_CASE(the_sample_budget_sets_the_rays_and_resumes_them) {
  auto r = small_fast_recipe();
  r.train.samples_per_step = 2000;
  Views v(r.data);
  auto a = make_trainer(r, v.train, v.train.images);
  BOOST_TEST(a->batch_rays() == 256);  // batch_size at the first step
  rn::StepStats s;
  for (int i = 0; i < 3; ++i) {
    const std::int64_t rays = a->batch_rays();
    s = a->step();
    BOOST_TEST(s.n_rays == rays);
  }
  const double per_ray = std::max(1.0, double(s.n_samples) / double(s.n_rays));
  const auto expected = std::clamp<std::int64_t>(std::llround(2000 / per_ray), 16, 1024);
  BOOST_TEST(a->batch_rays() == expected);
  // A resumed trainer draws the batch the uninterrupted one draws.
  TempDir dir("vc3d_budget_ckpt");
  a->save_checkpoint(dir.path / "c.pt");
  auto b = make_trainer(r, v.train, v.train.images);
  b->load_checkpoint(dir.path / "c.pt");
  BOOST_TEST(b->batch_rays() == a->batch_rays());
  BOOST_TEST(a->step().loss == b->step().loss);
  // Not with data parallelism: each process would choose its own batch.
  r.train.world_size = 2;
  BOOST_CHECK_THROW(rn::validate(r.train), std::invalid_argument);
}

BOOST_AUTO_TEST_SUITE_END()
