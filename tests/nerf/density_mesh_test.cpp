// Meshes of a field's density (vc3d-nerf export-mesh): an analytic ball, sampled densely and only
// where an occupancy grid says, and the shipped lego weights against the visual hull of the
// lego's training silhouettes.
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>

#include <boost/test/unit_test.hpp>

#include "config.h"
#include "density_mesh.h"
#include "nerf_recipe.h"
#include "test_files.h"
#include "vc3d/common/input_error.h"
#include "vc3d/geometry/marching_cubes.h"
#include "vc3d/rendering/image_io.h"
#include "vc3d/rendering/nerf.h"
#include "vc3d/rendering/nerf/blender_dataset.h"
#include "vc3d/rendering/rays.h"

namespace rn = vc3d::rendering::nerf;
namespace vt = vc3d::tools::nerf;
namespace fs = std::filesystem;

namespace {

// A ball of radius 0.5 around (0.1, -0.2, 0.05): sigma = 50 (1 + tanh((0.5 - |x - c|) / 0.02)),
// so the level 50 is the sphere itself.
class BallField : public rn::RadianceField {
 public:
  torch::Tensor density(const torch::Tensor& p) override {
    const auto c = torch::tensor({0.1f, -0.2f, 0.05f});
    return 50 * (1 + torch::tanh((0.5 - (p - c).norm(2, -1)) / 0.02));
  }
  vc3d::rendering::FieldOutput forward(const vc3d::rendering::FieldSamples& s) override {
    return {density(s.points), torch::zeros({s.points.size(0), 3})};
  }
  std::string describe() const override { return "ball"; }
};

double radius_error(const vc3d::geometry::TriangleMesh& m, const Eigen::RowVector3d& c, double r) {
  double worst = 0;
  for (Eigen::Index v = 0; v < m.vertices.rows(); ++v)
    worst = std::max(worst, std::abs((m.vertices.row(v) - c).norm() - r));
  return worst;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(density_mesh)

BOOST_AUTO_TEST_CASE(ball_is_closed_where_it_should_be_and_grid_skips_empty_space) {
  BallField field;
  const std::array<double, 6> box = {-1, -1, -1, 1, 1, 1};
  vt::DensityMeshOptions o;
  o.resolution = 64;  // voxel 1/32
  o.threshold = 50;
  const auto dense = vt::extract_density_mesh(field, box, nullptr, {}, o);
  BOOST_TEST(dense.open_edges == 0);
  BOOST_TEST(dense.nonmanifold_edges == 0);
  BOOST_TEST(vc3d::geometry::count_boundary_edges(dense.mesh) == 0);
  BOOST_TEST(dense.evaluated >= dense.grid_vertices);
  // Vertices on grid edges at the linear interpolation of sigma: within a few % of a voxel of
  // the sphere (tanh is nearly linear across one voxel at this width).
  const Eigen::RowVector3d c(0.1, -0.2, 0.05);
  BOOST_TEST(radius_error(dense.mesh, c, 0.5) < 0.1 / 32);
  const double volume = vc3d::geometry::mesh_signed_volume(dense.mesh);
  BOOST_TEST(std::abs(volume - 4.0 / 3.0 * M_PI * 0.125) < 0.01 * 4.0 / 3.0 * M_PI * 0.125);  // outward
  // An occupancy grid that knows the ball: the same mesh from a fraction of the evaluations.
  rn::OccupancyGridOptions go;
  go.aabb = box;
  go.resolution = 16;
  go.cell_fraction = 1.0;
  go.step_size = 0.01;
  rn::OccupancyGrid grid(go);
  grid.update([&](const torch::Tensor& p) { return field.density(p); }, at::detail::getDefaultCPUGenerator(), true);
  BOOST_TEST(grid.occupancy() < 0.2);
  const auto sparse = vt::extract_density_mesh(field, box, &grid, {}, o);
  BOOST_TEST(sparse.evaluated < dense.evaluated / 2);
  BOOST_TEST(sparse.mesh.vertices.rows() == dense.mesh.vertices.rows());
  BOOST_TEST(sparse.mesh.faces.rows() == dense.mesh.faces.rows());
  BOOST_TEST(sparse.open_edges == 0);
  // A box that cuts the ball: the density beyond the box is taken as zero, so the mesh closes
  // with a cap on the grid's border, within one voxel of the cut (export-mesh of a contracted
  // scene's foreground, whose field goes on beyond it); the ball itself reaches z = 0.55.
  const auto cut = vt::extract_density_mesh(field, {-1, -1, -1, 1, 1, 0.3}, nullptr, {}, o);
  BOOST_TEST(cut.open_edges == 0);
  const double voxel = 2.0 / o.resolution;
  BOOST_TEST(std::abs(cut.mesh.vertices.col(2).maxCoeff() - 0.3) <= voxel);
  // The capture's frame: x_capture = x_field / scale + centre.
  const rn::SceneTransform t{{1.0, 2.0, 3.0}, 0.25};
  const auto moved = vt::extract_density_mesh(field, box, &grid, t, o);
  BOOST_TEST(radius_error(moved.mesh, c / 0.25 + Eigen::RowVector3d(1, 2, 3), 2.0) < 0.4 / 32);
  o.resolution = 4;
  BOOST_CHECK_THROW(vt::extract_density_mesh(field, box, nullptr, {}, o), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(shipped_lego_mesh_is_closed_and_fits_the_visual_hull_box) {
  // Reference: the bounding box of the visual hull of the 100 training silhouettes (alpha > 0.5)
  // at 200 x 200, carved on a grid of spacing 0.02 over the recipe's box. The hull contains the
  // object, so its box is an outer bound (and cannot go below the box's floor, z = -0.5: no
  // camera looks from below); the mesh's box must match it to 0.05 on every face (2.5 hull voxels
  // and 2.5 mesh voxels at resolution 128; 2.2 of the 128 x 128 training pixels at the object's
  // distance of 4).
  const fs::path lego = fs::path(VC3D_SHARED_DATA_DIR) / "lego_400";
  if (!fs::exists(lego / "transforms_train.json")) {
    BOOST_TEST_MESSAGE("lego_400 not found under " << lego << "; skipped");
    return;
  }
  auto config = vc3d::tools::Config::from_file(fs::path(VC3D_SOURCE_DIR) / "configs" / "nerf_lego_fast.yaml");
  const auto recipe = vt::read_recipe(config);
  auto field = rn::make_field(recipe.field);
  rn::OccupancyGrid grid(*recipe.occupancy);
  rn::load_field_checkpoint(fs::path(VC3D_DATA_DIR) / "nerf" / "lego_fast.pt", *field, &grid);
  vt::DensityMeshOptions o;
  o.resolution = 128;  // voxel 0.02; the tool's default is 256
  const auto t0 = std::chrono::steady_clock::now();
  const auto m = vt::extract_density_mesh(*field, recipe.sampler.aabb, &grid, {}, o);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Eigen::RowVector3d lo = m.mesh.vertices.colwise().minCoeff(), hi = m.mesh.vertices.colwise().maxCoeff();
  BOOST_TEST_MESSAGE("lego mesh: " << m.mesh.vertices.rows() << " vertices, " << m.mesh.faces.rows()
                                   << " faces, " << m.open_edges << " open and " << m.nonmanifold_edges << " non-manifold edges, "
                                   << m.evaluated << " of " << m.grid_vertices << " vertices evaluated, "
                                   << seconds << " s; box " << lo << " .. " << hi);
  // The visual hull.
  rn::BlenderOptions bo;
  bo.width = bo.height = 200;
  bo.background = {1, 1, 1};
  const auto white = rn::load_blender_split(lego, "train", bo);
  bo.background = {0, 0, 0};
  const auto black = rn::load_blender_split(lego, "train", bo);
  const auto alpha = 1 - (white.images - black.images).mean(-1);  // (V, H, W)
  const auto& box = recipe.sampler.aabb;
  const double h = 0.02;
  std::vector<torch::Tensor> axes;
  for (int a = 0; a < 3; ++a)
    axes.push_back(torch::arange(box[a] + 0.5 * h, box[a + 3], h, torch::kDouble));
  const auto g = torch::meshgrid({axes[0], axes[1], axes[2]}, "ij");
  const auto points = torch::stack({g[0].flatten(), g[1].flatten(), g[2].flatten()}, 1).to(torch::kFloat);
  auto inside = torch::ones({points.size(0)}, torch::kBool);
  for (std::size_t v = 0; v < white.cameras.size(); ++v) {
    const auto ndc = vc3d::rendering::world_to_ndc(points, white.cameras[v]);
    const auto px = vc3d::rendering::ndc_to_pixel(ndc.narrow(1, 0, 2), white.cameras[v].image_size).round().to(torch::kLong);
    const auto col = px.select(1, 0), row = px.select(1, 1);
    const auto in_image = (col >= 0) & (col < 200) & (row >= 0) & (row < 200) & (ndc.select(1, 2) > 0);
    const auto a = alpha[v].flatten().index({(row.clamp(0, 199) * 200 + col.clamp(0, 199))});
    inside &= in_image & (a > 0.5);
  }
  const auto hull = points.index({inside}).to(torch::kDouble);
  BOOST_REQUIRE(hull.size(0) > 0);
  const auto hlo = std::get<0>(hull.min(0)) - 0.5 * h, hhi = std::get<0>(hull.max(0)) + 0.5 * h;
  BOOST_TEST_MESSAGE("visual hull box " << hlo[0].item<double>() << " " << hlo[1].item<double>() << " "
                                        << hlo[2].item<double>() << " .. " << hhi[0].item<double>() << " "
                                        << hhi[1].item<double>() << " " << hhi[2].item<double>());
  // Closed: no edge of an odd number of triangles. Marching cubes' cell cases leave a few edges
  // shared by four triangles where thin parts touch: reported, and bounded only loosely (under
  // 1% of the faces; the shipped weights give 250 for 153,632 faces).
  BOOST_TEST(m.open_edges == 0);
  BOOST_TEST(m.nonmanifold_edges < m.mesh.faces.rows() / 100);
  for (int a = 0; a < 3; ++a) {
    BOOST_TEST(std::abs(lo[a] - hlo[a].item<double>()) < 0.05, "axis " << a << " min " << lo[a] << " vs " << hlo[a].item<double>());
    BOOST_TEST(std::abs(hi[a] - hhi[a].item<double>()) < 0.05, "axis " << a << " max " << hi[a] << " vs " << hhi[a].item<double>());
  }
}

BOOST_AUTO_TEST_CASE(memory_estimate_counts_the_sampled_vertices_and_refuses_up_front) {
  BallField field;
  const std::array<double, 6> box = {-1, -1, -1, 1, 1, 1};
  rn::OccupancyGridOptions go;
  go.aabb = box;
  go.resolution = 16;
  go.cell_fraction = 1.0;
  rn::OccupancyGrid grid(go);
  grid.update([&](const torch::Tensor& p) { return field.density(p); }, at::detail::getDefaultCPUGenerator(), true);
  vt::DensityMeshOptions o;
  o.resolution = 32;
  o.threshold = 50;
  // The sampled vertices are counted exactly as extract_density_mesh samples them.
  const auto with_grid = vt::estimate_density_mesh_memory(field, box, &grid, o);
  const auto dense = vt::estimate_density_mesh_memory(field, box, nullptr, o);
  const auto sampled = vt::extract_density_mesh(field, box, &grid, {}, o).evaluated;
  const auto all = vt::extract_density_mesh(field, box, nullptr, {}, o).evaluated;
  const auto plain = [](std::int64_t n) {  // with thousands separators, as the message writes it
    std::string digits = std::to_string(n);
    for (int at = int(digits.size()) - 3; at > 0; at -= 3) digits.insert(std::size_t(at), ",");
    return digits;
  };
  BOOST_TEST(with_grid.detail.find(plain(sampled) + " of ") == 0, with_grid.detail);
  BOOST_TEST(dense.detail.find(plain(all) + " of ") == 0, dense.detail);
  BOOST_TEST(with_grid.what == "export-mesh --resolution 32");
  BOOST_TEST(with_grid.bytes < dense.bytes);
  // A finer grid costs more; 4096 on the whole box is the dense grid's values alone, 8 x 4099^3.
  o.resolution = 64;
  BOOST_TEST(vt::estimate_density_mesh_memory(field, box, &grid, o).bytes > with_grid.bytes);
  o.resolution = 4096;
  BOOST_TEST(vt::estimate_density_mesh_memory(field, box, nullptr, o).bytes > 8 * std::pow(4099.0, 3));
  // Refused before any sampling under a small limit, with the estimate in the message.
  o.resolution = 32;
  vc3d::testing::MemoryLimit limit("1000000");  // 1 MB
  BOOST_CHECK_THROW(vt::extract_density_mesh(field, box, &grid, {}, o), vc3d::InputError);
}

BOOST_AUTO_TEST_CASE(export_mesh_refuses_a_grid_beyond_memory_and_writes_nothing) {
  const std::string tool = std::string(VC3D_BIN_DIR) + "/vc3d-nerf export-mesh --config " +
                           std::string(VC3D_SOURCE_DIR) + "/configs/nerf_lego_fast.yaml --threads 1";
  const fs::path out = fs::temp_directory_path() / ("vc3d_export_mesh_memory_" + std::to_string(::getpid()));
  fs::remove_all(out);
  const fs::path log = out.string() + ".log";
  auto run = [&](const std::string& args) {
    const int status = std::system((tool + args + " --output-dir " + out.string() + " > " + log.string() + " 2>&1").c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  {
    // The shipped lego at resolution 64 needs about 68 MiB; 10 MB is refused.
    vc3d::testing::MemoryLimit limit("10000000");
    BOOST_TEST(run(" --resolution 64") == 2);
    const std::string text = vc3d::testing::read_text(log);
    BOOST_TEST(text.find("export-mesh --resolution 64 needs about") != std::string::npos, text);
    BOOST_TEST(text.find("grid vertices sampled") != std::string::npos, text);
    BOOST_TEST(!fs::exists(out));
  }
  {
    // Resolution 4096 needs about 95 GiB: refused under 20 GB in about a second, nothing written.
    vc3d::testing::MemoryLimit limit("20000000000");
    const auto start = std::chrono::steady_clock::now();
    BOOST_TEST(run(" --resolution 4096") == 2, vc3d::testing::read_text(log));
    BOOST_TEST(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() < 20);
    BOOST_TEST(!fs::exists(out));
  }
  fs::remove(log);
}

BOOST_AUTO_TEST_SUITE_END()
