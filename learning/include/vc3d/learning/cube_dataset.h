#pragma once
// The cube dataset of the course's Problem 2, generated deterministically: per cube, 16 views,
// each a shaded 256x256 PNG and 1024 surface points in that view's camera coordinates, in a clean
// and a noisy variant. Camera frame, projection and noise model: docs/conventions.md, "learning".

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <torch/types.h>

namespace vc3d::learning {

/// Options of the cube generator; every field is validated by validate().
struct CubeDatasetOptions {
  int num_cubes = 100;           // cubes 0 .. num_cubes-1
  int views_per_cube = 16;       // views 0 .. views_per_cube-1 per cube
  int image_size = 256;          // square PNG side, pixels
  int points_per_view = 1024;    // surface points per view (PLY)
  std::uint64_t seed = 0;        // everything is a deterministic function of (seed, cube, view)
  double min_side = 0.5;         // cube side length drawn uniformly in [min_side, max_side]
  double max_side = 1.5;         // scene units
  double camera_distance = 4.0;  // distance from the camera centre to the cube centre
  double focal = 2.5;            // focal length in NDC units (PyTorch3D convention)
  double min_elevation_deg = 10; // camera elevation above the cube's equator, uniform in
  double max_elevation_deg = 50; //   [min, max] degrees
  // Noisy variant (simulated capture), all relative to the cube's side s:
  double jitter = 0.02;          // Gaussian jitter per coordinate, sigma = jitter * s
  double outlier_fraction = 0.03;// fraction of points replaced by uniform outliers
  double outlier_margin = 0.5;   // outliers uniform in the cube grown by margin * s on each side
  int holes = 0;                 // surface discs with no points (their points are resampled)
  double hole_radius = 0.15;     // disc radius, fraction of s
};

/// Throws std::invalid_argument naming the first field out of range.
void validate(const CubeDatasetOptions& options);

/// One camera: p_cam = rotation * (p_world - eye), rotation row-major (rows = camera axes +X left,
/// +Y up, +Z forward, in world coordinates). The cube is axis-aligned, centred at the world origin.
struct CubeCamera {
  std::array<double, 3> eye{};
  std::array<double, 9> rotation{};
};

/// One cube: side length, colour and its cameras.
struct CubeScene {
  double side = 1.0;                     // scene units
  std::array<double, 3> colour{};        // linear RGB in [0, 1]
  std::vector<CubeCamera> views;         // views_per_cube cameras
};

/// The cube `cube` (0-based) of the dataset defined by `options` (deterministic).
CubeScene make_cube_scene(int cube, const CubeDatasetOptions& options);

/// Renders one view by exact ray-box intersection with Lambertian shading (light fixed in the
/// camera frame) on a black background, 2x2 supersampled. Returns (H, W, 3) uint8 RGB.
torch::Tensor render_cube(const CubeScene& scene, int view, const CubeDatasetOptions& options);

/// Samples points_per_view points uniformly on the cube's surface (area-weighted over the six
/// faces) in the camera coordinates of `view`; `noisy` applies the capture model of `options`.
/// Returns (P, 3) float64. Deterministic in (seed, cube, view, noisy).
torch::Tensor sample_cube_points(const CubeScene& scene, int cube, int view, bool noisy,
                                 const CubeDatasetOptions& options);

/// Writes DIR/{clean,noisy}/<cube>/<view>.{png,ply} (binary little-endian float PLY) and
/// DIR/meta.json (options, per-cube side, colour and cameras), every file atomically.
/// Throws std::invalid_argument for bad options, std::runtime_error on IO failure.
void write_cube_dataset(const std::filesystem::path& dir, const CubeDatasetOptions& options);

/// What DIR/meta.json says about a dataset (the generator's options; defaults where a key is
/// absent).
struct CubeDatasetMeta {
  double focal = 2.5;       // NDC focal length of the cameras
  int num_cubes = 100;      // cubes generated
  int views_per_cube = 16;  // views per cube
  int image_size = 256;     // rendered image side, pixels
  int points_per_view = 1024;  // points per cloud (1024 in files written without the key)
};

/// Reads DIR/meta.json. Throws vc3d::InputError (a std::runtime_error) naming the file when it
/// is missing, not JSON, lacks one of the four options, or holds a value of the wrong type or range.
CubeDatasetMeta read_cube_meta(const std::filesystem::path& dir);

/// Views of a set of cubes loaded for training: images resized to image_size.
struct CubeSamples {
  torch::Tensor images;  // (K, 3, S, S) float32 in [0, 1]
  torch::Tensor points;  // (K, P, 3) float32, camera coordinates of each view
  torch::Tensor cube;    // (K,) int64 cube index
  torch::Tensor view;    // (K,) int64 view index
};

/// The two variants of the data set, each a folder DIR/<name>/.
enum class CubeVariant {
  clean,  // exact surface samples
  noisy,  // jitter, outliers and holes (CubeDatasetOptions' noise model)
};
/// "clean" or "noisy": the variant's folder name.
std::string to_string(CubeVariant variant);
/// The variant named `name`; throws std::invalid_argument listing the valid names.
CubeVariant parse_cube_variant(const std::string& name);

/// Loads every view of `cubes` from DIR/<variant>/, images area-resized to image_size x
/// image_size. Throws std::invalid_argument for a bad size, vc3d::InputError (a
/// std::runtime_error) for a missing or unreadable file or clouds of differing sizes.
CubeSamples load_cube_samples(const std::filesystem::path& dir, CubeVariant variant,
                              const std::vector<int>& cubes, int image_size);

/// The cube indices found in DIR/<variant>/ (folders named by an integer), sorted.
std::vector<int> list_cubes(const std::filesystem::path& dir, CubeVariant variant);

}  // namespace vc3d::learning
