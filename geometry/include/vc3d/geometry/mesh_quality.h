#pragma once
// Quality of a reconstructed mesh against a reference mesh, from area-uniform surface samples and
// exact point-to-triangle distances (CGAL's AABB tree). Definitions: docs/conventions.md.

#include <cstdint>

#include "vc3d/geometry/types.h"

namespace vc3d::geometry {

/// Options of mesh_quality.
struct MeshQualityOptions {
  int samples = 100000;          // area-uniform samples drawn on each mesh
  std::uint32_t seed = 1;        // sampling seed (results are deterministic for a seed)
  double fscore_fraction = 0.01; // F-score threshold tau as a fraction of the reference's bbox diagonal
};

/// Distances are in the meshes' units; `_rel` fields divide by the reference's bbox diagonal.
struct MeshQuality {
  double accuracy = 0;      ///< mean distance from reconstruction samples to the reference
  double completeness = 0;  ///< mean distance from reference samples to the reconstruction
  double chamfer = 0;       ///< (accuracy + completeness) / 2
  double hausdorff = 0;     ///< max of both directions' maximum distance
  double precision = 0;     ///< fraction of reconstruction samples within tau of the reference
  double recall = 0;        ///< fraction of reference samples within tau of the reconstruction
  double fscore = 0;        ///< 2 P R / (P + R) (0 when both are 0)
  double normal_consistency = 0;  ///< mean |n_sample . n_closest face|, both directions
  double signed_offset = 0; ///< mean signed distance of reconstruction samples to the reference,
                            ///< positive on the side the reference's face normals point to
                            ///< (outside for an outward-oriented reference): the shrink/grow bias
  double diagonal = 0;      ///< reference bbox diagonal
  double tau = 0;           ///< F-score threshold
  double chamfer_rel = 0, hausdorff_rel = 0;
};

/// Area-uniform random samples on a mesh with the face normals at them (seeded).
/// `points`, `normals`: n x 3 on return. Throws std::invalid_argument for n < 1 or a mesh without
/// area.
void sample_mesh(const TriangleMesh& mesh, int n, std::uint32_t seed, Points& points,
                 Points& normals);

/// Euclidean distance from each point to the closest point of the mesh's triangles
/// (CGAL AABB tree, OpenMP over points); `closest_normals` (optional) gets the unit normal of the
/// closest face; `signed_distance` (optional) the distance signed by which side of that face's
/// plane the point lies on ((p - closest) . n). Throws std::invalid_argument for a mesh without
/// faces.
Eigen::VectorXd point_to_mesh_distance(const Points& points, const TriangleMesh& mesh,
                                       Points* closest_normals = nullptr,
                                       Eigen::VectorXd* signed_distance = nullptr);

/// Chamfer (symmetric mean of point-to-surface distances), Hausdorff, F-score at tau and normal
/// consistency of `reconstruction` against `reference`, plus the signed offset (bias).
/// Throws std::invalid_argument for empty meshes or bad options.
MeshQuality mesh_quality(const TriangleMesh& reconstruction, const TriangleMesh& reference,
                         const MeshQualityOptions& options = {});

}  // namespace vc3d::geometry
