// The cube dataset generator and loader. Rendering is an exact ray-box (slab) intersection of our
// own, so the dataset does not depend on the volume renderer; PNG via OpenCV, PLY via
// vc3d::geometry, both written atomically.
#include "vc3d/learning/cube_dataset.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <fstream>
#include <optional>
#include <sstream>
#include <random>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vc3d/common/atomic_file.h"
#include "vc3d/common/deferred_sync.h"
#include "vc3d/common/input_error.h"
#include "vc3d/geometry/ply_io.h"
#include "vc3d/rendering/image_io.h"
#include "vc3d/common/check.h"

namespace vc3d::learning {
namespace {

using Vec3 = std::array<double, 3>;
constexpr double kPi = 3.14159265358979323846;

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
Vec3 normalized(const Vec3& a) {
  const double n = std::sqrt(dot(a, a));
  return {a[0] / n, a[1] / n, a[2] / n};
}

// splitmix64 over (seed, cube, view, stream): independent, order-free random streams.
std::uint64_t mix(std::uint64_t seed, std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  std::uint64_t z = seed;
  for (std::uint64_t v : {a, b, c}) {
    z += 0x9E3779B97F4A7C15ULL + v;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
  }
  return z;
}

Vec3 hsv_to_rgb(double h, double s, double v) {
  const double c = v * s, hp = h * 6.0, x = c * (1 - std::abs(std::fmod(hp, 2.0) - 1));
  Vec3 rgb{};
  const int k = static_cast<int>(hp) % 6;
  const Vec3 table[6] = {{c, x, 0}, {x, c, 0}, {0, c, x}, {0, x, c}, {x, 0, c}, {c, 0, x}};
  rgb = table[k];
  const double m = v - c;
  return {rgb[0] + m, rgb[1] + m, rgb[2] + m};
}

Vec3 to_camera(const CubeCamera& cam, const Vec3& p) {
  const Vec3 d = sub(p, cam.eye);
  const auto& r = cam.rotation;
  return {r[0] * d[0] + r[1] * d[1] + r[2] * d[2], r[3] * d[0] + r[4] * d[1] + r[5] * d[2],
          r[6] * d[0] + r[7] * d[1] + r[8] * d[2]};
}

// A point uniform on the surface of the cube [-h, h]^3 (the six faces have equal area).
Vec3 surface_point(double h, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-h, h);
  std::uniform_int_distribution<int> face(0, 5);
  const int f = face(rng);
  Vec3 p{u(rng), u(rng), u(rng)};
  p[f / 2] = (f % 2 == 0) ? -h : h;
  return p;
}

void check(bool ok, const std::string& field, double value, const std::string& expected) {
  vc3d::common::require(ok, "CubeDatasetOptions." + field, value, expected);
}

}  // namespace

void validate(const CubeDatasetOptions& o) {
  check(o.num_cubes >= 1 && o.num_cubes <= 100000, "num_cubes", o.num_cubes, "1..100000");
  check(o.views_per_cube >= 1 && o.views_per_cube <= 1000, "views_per_cube", o.views_per_cube, "1..1000");
  check(o.image_size >= 8 && o.image_size <= 4096, "image_size", o.image_size, "8..4096");
  check(o.points_per_view >= 1 && o.points_per_view <= 10000000, "points_per_view", o.points_per_view,
        "1..1e7");
  check(o.min_side > 0 && std::isfinite(o.min_side), "min_side", o.min_side, "> 0");
  check(o.max_side >= o.min_side && std::isfinite(o.max_side), "max_side", o.max_side, ">= min_side");
  check(o.focal > 0 && std::isfinite(o.focal), "focal", o.focal, "> 0");
  // The whole cube (circumradius sqrt(3)/2 s) must lie in front of the camera and in the frame.
  const double radius = std::sqrt(3.0) / 2 * o.max_side;
  check(std::isfinite(o.camera_distance) && o.camera_distance > radius * std::sqrt(1 + o.focal * o.focal),
        "camera_distance", o.camera_distance, "large enough to keep the largest cube in the frame");
  check(o.min_elevation_deg >= -89 && o.min_elevation_deg <= o.max_elevation_deg, "min_elevation_deg",
        o.min_elevation_deg, "-89..max_elevation_deg");
  check(o.max_elevation_deg <= 89, "max_elevation_deg", o.max_elevation_deg, "<= 89");
  check(o.jitter >= 0 && o.jitter < 1, "jitter", o.jitter, "0 <= jitter < 1");
  check(o.outlier_fraction >= 0 && o.outlier_fraction <= 1, "outlier_fraction", o.outlier_fraction, "0..1");
  check(o.outlier_margin >= 0 && o.outlier_margin <= 10, "outlier_margin", o.outlier_margin, "0..10");
  check(o.holes >= 0 && o.holes <= 100, "holes", o.holes, "0..100");
  check(o.hole_radius > 0 && o.hole_radius <= 0.4, "hole_radius", o.hole_radius, "0 < r <= 0.4");
}

CubeScene make_cube_scene(int cube, const CubeDatasetOptions& o) {
  validate(o);
  if (cube < 0) throw std::invalid_argument("cube is " + std::to_string(cube) + "; expected >= 0");
  std::mt19937_64 rng(mix(o.seed, static_cast<std::uint64_t>(cube), 0xC0BE, 0));
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  CubeScene scene;
  scene.side = o.min_side + (o.max_side - o.min_side) * u01(rng);
  const double hue = std::fmod(0.13 + 0.6180339887498949 * cube, 1.0);  // golden-ratio hues
  scene.colour = hsv_to_rgb(hue, 0.55 + 0.4 * u01(rng), 0.75 + 0.25 * u01(rng));
  const double azimuth0 = 2 * kPi * u01(rng);
  for (int v = 0; v < o.views_per_cube; ++v) {
    const double az = azimuth0 + 2 * kPi * v / o.views_per_cube + 0.3 * (u01(rng) - 0.5);
    const double el = (o.min_elevation_deg + (o.max_elevation_deg - o.min_elevation_deg) * u01(rng)) *
                      kPi / 180;
    CubeCamera cam;
    cam.eye = {o.camera_distance * std::cos(el) * std::sin(az), o.camera_distance * std::sin(el),
               o.camera_distance * std::cos(el) * std::cos(az)};
    // look_at: +Z towards the cube centre, +X = up x Z (left in the image), +Y = Z x X (up).
    const Vec3 z = normalized({-cam.eye[0], -cam.eye[1], -cam.eye[2]});
    const Vec3 x = normalized(cross({0, 1, 0}, z));
    const Vec3 y = cross(z, x);
    cam.rotation = {x[0], x[1], x[2], y[0], y[1], y[2], z[0], z[1], z[2]};
    scene.views.push_back(cam);
  }
  return scene;
}

torch::Tensor render_cube(const CubeScene& scene, int view, const CubeDatasetOptions& o) {
  validate(o);
  if (view < 0 || view >= static_cast<int>(scene.views.size()))
    throw std::invalid_argument("view is " + std::to_string(view) + "; expected 0.." +
                                std::to_string(scene.views.size() - 1));
  const CubeCamera& cam = scene.views[view];
  const auto& r = cam.rotation;
  const int S = o.image_size;
  const double h = scene.side / 2;
  const Vec3 light = normalized({0.5, 0.7, -1.0});  // camera frame: upper left, towards the camera
  torch::Tensor image = torch::zeros({S, S, 3}, torch::kUInt8);
  std::uint8_t* out = image.data_ptr<std::uint8_t>();
  constexpr int kSub = 2;  // 2x2 supersampling
#pragma omp parallel for schedule(static)
  for (int row = 0; row < S; ++row) {
    for (int col = 0; col < S; ++col) {
      Vec3 acc{0, 0, 0};
      for (int sy = 0; sy < kSub; ++sy)
        for (int sx = 0; sx < kSub; ++sx) {
          // NDC: +x left, +y up; the top-left pixel corner is (+1, +1).
          const double xn = 1 - 2 * (col + (sx + 0.5) / kSub) / S;
          const double yn = 1 - 2 * (row + (sy + 0.5) / kSub) / S;
          const Vec3 dc{xn / o.focal, yn / o.focal, 1.0};
          // World direction: R^T dc.
          const Vec3 d{r[0] * dc[0] + r[3] * dc[1] + r[6] * dc[2], r[1] * dc[0] + r[4] * dc[1] + r[7] * dc[2],
                       r[2] * dc[0] + r[5] * dc[1] + r[8] * dc[2]};
          double tmin = -INFINITY, tmax = INFINITY;
          int axis = -1;
          bool miss = false;
          for (int k = 0; k < 3 && !miss; ++k) {
            if (std::abs(d[k]) < 1e-300) {
              if (std::abs(cam.eye[k]) > h) miss = true;
              continue;
            }
            double t1 = (-h - cam.eye[k]) / d[k], t2 = (h - cam.eye[k]) / d[k];
            if (t1 > t2) std::swap(t1, t2);
            if (t1 > tmin) {
              tmin = t1;
              axis = k;
            }
            tmax = std::min(tmax, t2);
          }
          if (miss || axis < 0 || tmin > tmax || tmin <= 0) continue;
          Vec3 nw{0, 0, 0};
          nw[axis] = d[axis] > 0 ? -1.0 : 1.0;
          const Vec3 nc{r[0] * nw[0] + r[1] * nw[1] + r[2] * nw[2], r[3] * nw[0] + r[4] * nw[1] + r[5] * nw[2],
                        r[6] * nw[0] + r[7] * nw[1] + r[8] * nw[2]};
          const double shade = 0.3 + 0.7 * std::max(0.0, dot(nc, light));
          for (int c = 0; c < 3; ++c) acc[c] += scene.colour[c] * shade;
        }
      for (int c = 0; c < 3; ++c) {
        const double v = acc[c] / (kSub * kSub);
        out[(static_cast<std::int64_t>(row) * S + col) * 3 + c] =
            static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0, 1.0) * 255));
      }
    }
  }
  return image;
}

torch::Tensor sample_cube_points(const CubeScene& scene, int cube, int view, bool noisy,
                                 const CubeDatasetOptions& o) {
  validate(o);
  if (view < 0 || view >= static_cast<int>(scene.views.size()))
    throw std::invalid_argument("view is " + std::to_string(view) + "; expected 0.." +
                                std::to_string(scene.views.size() - 1));
  const double s = scene.side, h = s / 2;
  const int P = o.points_per_view;
  std::mt19937_64 base(mix(o.seed, static_cast<std::uint64_t>(cube), static_cast<std::uint64_t>(view), 1));
  std::mt19937_64 noise(mix(o.seed, static_cast<std::uint64_t>(cube), static_cast<std::uint64_t>(view), 2));
  // Holes (noisy only): discs on random faces; points falling inside are drawn again.
  std::vector<Vec3> hole_centres;
  if (noisy)
    for (int k = 0; k < o.holes; ++k) hole_centres.push_back(surface_point(h, noise));
  const double hole_r2 = (o.hole_radius * s) * (o.hole_radius * s);
  auto in_hole = [&](const Vec3& p) {
    for (const Vec3& c : hole_centres) {
      const Vec3 d = sub(p, c);
      if (dot(d, d) < hole_r2) return true;
    }
    return false;
  };
  std::vector<Vec3> pts(static_cast<std::size_t>(P));
  for (int i = 0; i < P; ++i) {
    Vec3 p = surface_point(h, base);
    for (int tries = 0; in_hole(p) && tries < 1000; ++tries) p = surface_point(h, base);
    pts[i] = p;
  }
  if (noisy) {
    std::normal_distribution<double> gauss(0.0, o.jitter * s);
    for (Vec3& p : pts)
      for (double& c : p) c += gauss(noise);
    const int n_out = static_cast<int>(std::floor(o.outlier_fraction * P));
    std::vector<int> order(static_cast<std::size_t>(P));
    for (int i = 0; i < P; ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), noise);
    const double g = h + o.outlier_margin * s;
    std::uniform_real_distribution<double> u(-g, g);
    for (int k = 0; k < n_out; ++k) pts[order[k]] = {u(noise), u(noise), u(noise)};
  }
  torch::Tensor out = torch::empty({P, 3}, torch::kDouble);
  auto a = out.accessor<double, 2>();
  for (int i = 0; i < P; ++i) {
    const Vec3 c = to_camera(scene.views[view], pts[i]);
    for (int k = 0; k < 3; ++k) a[i][k] = c[k];
  }
  return out;
}

void write_cube_dataset(const std::filesystem::path& dir, const CubeDatasetOptions& o) {
  validate(o);
  nlohmann::json meta;
  meta["format"] = "vc3d cube dataset 1";
  meta["options"] = {{"num_cubes", o.num_cubes},       {"views_per_cube", o.views_per_cube},
                     {"image_size", o.image_size},     {"points_per_view", o.points_per_view},
                     {"seed", o.seed},                 {"min_side", o.min_side},
                     {"max_side", o.max_side},         {"camera_distance", o.camera_distance},
                     {"focal", o.focal},               {"min_elevation_deg", o.min_elevation_deg},
                     {"max_elevation_deg", o.max_elevation_deg}, {"jitter", o.jitter},
                     {"outlier_fraction", o.outlier_fraction},   {"outlier_margin", o.outlier_margin},
                     {"holes", o.holes},               {"hole_radius", o.hole_radius}};
  meta["camera"] = "p_cam = R (p_world - eye); +X left, +Y up, +Z forward; NDC x = focal X / Z";
  std::vector<CubeScene> scenes(static_cast<std::size_t>(o.num_cubes));
  std::exception_ptr error;
  // One flush for the thousands of images and clouds; meta.json, written last and durably, marks
  // a complete data set.
  std::optional<DeferredSync> deferred(std::in_place, dir);
#pragma omp parallel for schedule(dynamic, 1)
  for (int c = 0; c < o.num_cubes; ++c) {
    try {
      scenes[c] = make_cube_scene(c, o);
      for (int v = 0; v < o.views_per_cube; ++v) {
        const torch::Tensor img = render_cube(scenes[c], v, o);
        const torch::Tensor rgb = img.to(torch::kFloat) / 255;  // write_png rounds back exactly
        for (const CubeVariant variant : {CubeVariant::clean, CubeVariant::noisy}) {
          const auto folder = dir / to_string(variant) / std::to_string(c);
          rendering::write_png(folder / (std::to_string(v) + ".png"), rgb);
          const torch::Tensor p = sample_cube_points(scenes[c], c, v, variant == CubeVariant::noisy, o);
          geometry::PointCloud cloud;
          cloud.points = Eigen::Map<const geometry::Points>(p.data_ptr<double>(), p.size(0), 3);
          geometry::write_ply_points(folder / (std::to_string(v) + ".ply"), cloud,
                                     geometry::PlyWriteOptions{true, true});
        }
      }
    } catch (...) {
#pragma omp critical(cube_dataset_error)
      if (!error) error = std::current_exception();
    }
  }
  deferred.reset();
  if (error) std::rethrow_exception(error);
  for (int c = 0; c < o.num_cubes; ++c) {
    nlohmann::json cams = nlohmann::json::array();
    for (const auto& cam : scenes[c].views) cams.push_back({{"eye", cam.eye}, {"rotation", cam.rotation}});
    meta["cubes"].push_back({{"cube", c}, {"side", scenes[c].side}, {"colour", scenes[c].colour},
                             {"views", cams}});
  }
  write_text_atomically(dir / "meta.json", meta.dump(1));
}

CubeDatasetMeta read_cube_meta(const std::filesystem::path& dir) {
  const auto path = dir / "meta.json";
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": missing or unreadable (expected vc3d-cubes output)");
  std::stringstream text;
  text << in.rdbuf();
  const nlohmann::json j = nlohmann::json::parse(text.str(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) throw InputError(path.string() + ": malformed JSON");
  if (!j.is_object() || !j.contains("options") || !j["options"].is_object())
    throw InputError(path.string() + ": expected an object with an 'options' object");
  const nlohmann::json& opt = j["options"];
  CubeDatasetMeta meta;
  auto present = [&](const char* key) {
    if (!opt.contains(key)) throw InputError(path.string() + ": options." + key + " is missing (expected vc3d-cubes output)");
  };
  auto number = [&](const char* key, double lo, double hi) {
    present(key);
    const nlohmann::json& v = opt[key];
    if (!v.is_number()) throw InputError(path.string() + ": options." + key + " is not a number");
    const double x = v.get<double>();
    if (!(x >= lo && x <= hi))
      throw InputError(path.string() + ": options." + key + " is " + v.dump() + "; expected " +
                       std::to_string(lo) + ".." + std::to_string(hi));
    return x;
  };
  auto count = [&](const char* key, int lo, int hi) {
    present(key);
    const nlohmann::json& v = opt[key];
    if (!v.is_number_integer()) throw InputError(path.string() + ": options." + key + " is not an integer");
    const auto x = v.get<long long>();
    if (x < lo || x > hi)
      throw InputError(path.string() + ": options." + key + " is " + std::to_string(x) + "; expected " +
                       std::to_string(lo) + ".." + std::to_string(hi));
    return static_cast<int>(x);
  };
  meta.focal = number("focal", 1e-6, 1e6);
  meta.num_cubes = count("num_cubes", 1, 100000);
  meta.views_per_cube = count("views_per_cube", 1, 1000);
  meta.image_size = count("image_size", 8, 4096);
  if (opt.contains("points_per_view")) meta.points_per_view = count("points_per_view", 1, 10000000);
  return meta;
}

std::string to_string(CubeVariant variant) { return variant == CubeVariant::clean ? "clean" : "noisy"; }

CubeVariant parse_cube_variant(const std::string& name) {
  if (name == "clean") return CubeVariant::clean;
  if (name == "noisy") return CubeVariant::noisy;
  throw std::invalid_argument("variant is '" + name + "'; expected clean or noisy");
}

std::vector<int> list_cubes(const std::filesystem::path& dir, CubeVariant variant) {
  const auto root = dir / to_string(variant);
  if (!std::filesystem::is_directory(root))
    throw InputError("cube dataset folder " + root.string() + " does not exist");
  std::vector<int> cubes;
  for (const auto& e : std::filesystem::directory_iterator(root)) {
    if (!e.is_directory()) continue;
    const std::string name = e.path().filename().string();
    if (!name.empty() && std::all_of(name.begin(), name.end(), ::isdigit)) cubes.push_back(std::stoi(name));
  }
  std::sort(cubes.begin(), cubes.end());
  return cubes;
}

CubeSamples load_cube_samples(const std::filesystem::path& dir, CubeVariant variant,
                              const std::vector<int>& cubes, int image_size) {
  if (image_size < 8 || image_size > 4096)
    throw std::invalid_argument("image_size is " + std::to_string(image_size) + "; expected 8..4096");
  struct Item {
    int cube, view;
    std::filesystem::path png, ply;
  };
  std::vector<Item> items;
  for (int c : cubes) {
    const auto folder = dir / to_string(variant) / std::to_string(c);
    if (!std::filesystem::is_directory(folder))
      throw InputError("cube folder " + folder.string() + " does not exist");
    for (int v = 0;; ++v) {
      const auto png = folder / (std::to_string(v) + ".png");
      if (!std::filesystem::exists(png)) break;
      items.push_back({c, v, png, folder / (std::to_string(v) + ".ply")});
    }
  }
  if (items.empty()) throw InputError("no views found under " + (dir / to_string(variant)).string());
  const auto K = static_cast<std::int64_t>(items.size());
  std::vector<torch::Tensor> clouds(items.size());
  CubeSamples out;
  out.images = torch::empty({K, 3, image_size, image_size}, torch::kFloat);
  out.cube = torch::empty({K}, torch::kLong);
  out.view = torch::empty({K}, torch::kLong);
  std::exception_ptr error;
#pragma omp parallel for schedule(dynamic, 4)
  for (std::int64_t k = 0; k < K; ++k) {
    try {
      const cv::Mat bgr = cv::imread(items[k].png.string(), cv::IMREAD_COLOR);
      if (bgr.empty()) throw InputError("cannot read image " + items[k].png.string());
      cv::Mat rgb, small;
      cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
      cv::resize(rgb, small, cv::Size(image_size, image_size), 0, 0, cv::INTER_AREA);
      const torch::Tensor hwc =
          torch::from_blob(small.data, {image_size, image_size, 3}, torch::kUInt8).clone();
      out.images[k] = hwc.permute({2, 0, 1}).to(torch::kFloat) / 255.0;
      const geometry::PointCloud cloud = geometry::read_ply_points(items[k].ply);
      clouds[k] = torch::from_blob(const_cast<double*>(cloud.points.data()), {cloud.points.rows(), 3},
                                   torch::kDouble)
                      .to(torch::kFloat);
      out.cube[k] = items[k].cube;
      out.view[k] = items[k].view;
    } catch (...) {
#pragma omp critical(cube_load_error)
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
  for (std::int64_t k = 1; k < K; ++k)
    if (clouds[k].size(0) != clouds[0].size(0))
      throw InputError("cloud " + items[k].ply.string() + " has " + std::to_string(clouds[k].size(0)) +
                               " points; expected " + std::to_string(clouds[0].size(0)) + " like the others");
  out.points = torch::stack(clouds);
  return out;
}

}  // namespace vc3d::learning
