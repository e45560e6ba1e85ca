#pragma once
// What vc3d-reconstruct writes for one reconstruction, shared with vc3d-surface-experiment:
// mesh.ply, constraints.ply (coloured by value), constraints.png, mesh.png and metrics.json.

#include <filesystem>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "distributed.h"
#include "vc3d/geometry/mesh_quality.h"
#include "vc3d/geometry/point_io.h"
#include "vc3d/geometry/reconstruct.h"

namespace vc3d::tools::surface {

struct RunOutputs {
  geometry::Reconstruction reconstruction;
  std::optional<geometry::MeshQuality> quality;
  nlohmann::json metrics;  ///< what metrics.json holds
};

/// Reconstructs `cloud`, measures it against `reference` when given, and writes every output
/// into `out_dir` (atomically, one file at a time). `image_size` is the PNG side in pixels.
RunOutputs run_and_write(const geometry::PointCloud& cloud, const geometry::ReconstructOptions& options,
                         const geometry::TriangleMesh* reference,
                         const geometry::MeshQualityOptions& quality_options,
                         const std::filesystem::path& out_dir, int image_size);

/// The same from a point file (any format of point_io.h; binary PLY streamed for MLS (geometry::reconstruct_file), with progress lines
/// on stderr prefixed by `label`; under MPI the bricks are shared over `world` and only rank 0
/// writes (the other ranks return empty outputs). metrics.json records `ranks` and `per_rank`.
/// `resume` (one process only): the brick loop polls vc3d::interrupt_requested() (a signal then
/// stops it at a brick boundary instead of ending the process) and skips the bricks it holds;
/// when it stopped (resume->stopped), nothing is written and the outputs are empty.
RunOutputs run_and_write_file(const std::filesystem::path& input, const geometry::ReconstructOptions& options,
                              const geometry::TriangleMesh* reference,
                              const geometry::MeshQualityOptions& quality_options,
                              const std::filesystem::path& out_dir, int image_size, const std::string& label,
                              const World& world = {}, geometry::FileFormat mesh_format = geometry::FileFormat::ply,
                              geometry::BrickResume* resume = nullptr);

/// Writes the outputs of a finished reconstruction (mesh.<ply|obj|off> with vertex normals, float32
/// binary for PLY; constraints.ply with f as the `quality` property and as colours; pictures;
/// metrics.json) and returns them; `cloud` (may be null) gives reference methods their
/// constraints picture.
RunOutputs write_outputs(geometry::Reconstruction reconstruction, const geometry::PointCloud* cloud,
                         const geometry::ReconstructOptions& options, const geometry::TriangleMesh* reference,
                         const geometry::MeshQualityOptions& quality_options,
                         const std::filesystem::path& out_dir, int image_size,
                         geometry::FileFormat mesh_format = geometry::FileFormat::ply);

/// The outputs write_outputs() wrote into `out_dir`, read back: mesh.ply (PLY only), constraints.ply
/// (when present; f from its `quality` property), and from metrics.json the quality, grid, MLS
/// statistics, counts and stage times. The mesh's faces are the triangles the run measured; the
/// constraints and vertices are the float32 copies the files hold. Throws vc3d::InputError (or
/// the PLY reader's errors) for a missing or malformed file. Stage times come back ordered by name.
RunOutputs read_outputs(const std::filesystem::path& out_dir);

/// Peak resident memory of this process so far (bytes; getrusage).
std::int64_t peak_rss_bytes();

/// JSON object of a MeshQuality.
nlohmann::json to_json(const geometry::MeshQuality& q);

/// The MeshQuality of a to_json() object. Throws nlohmann::json::exception for a missing key.
geometry::MeshQuality quality_from_json(const nlohmann::json& j);

/// Writes `json` (pretty-printed) atomically.
void write_json(const std::filesystem::path& path, const nlohmann::json& json);

}  // namespace vc3d::tools::surface

namespace vc3d::tools {
class Config;
}

namespace vc3d::tools::surface {

/// Reads every reconstruction key of `config` (mls.*, constraints.*, grid.*, cgal_mesher.*,
/// reference.*, normals.*) into `options`, defaults recorded for those missing.
/// Throws ConfigError / std::invalid_argument for bad values.
void read_reconstruct_options(Config& config, geometry::ReconstructOptions& options);

}  // namespace vc3d::tools::surface
