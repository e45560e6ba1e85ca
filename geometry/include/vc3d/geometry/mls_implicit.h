#pragma once
// Moving least squares (MLS) implicit function from offset constraints (course Problem 3-2;
// Shen, O'Brien and Shewchuk 2004; Levin 1998), evaluated on a narrow band of a regular grid.

#include <memory>
#include <string>

#include "vc3d/geometry/grid.h"
#include "vc3d/geometry/offset_constraints.h"

namespace vc3d::geometry {

/// Weight theta(r) of a constraint at distance r from the evaluation point, support h.
enum class MlsWeight {
  wendland,  ///< (1 - r/h)^4 (4 r/h + 1) for r < h, else 0 (Wendland 1995, C2, compact)
  gaussian,  ///< exp(-(r / (h / 2))^2) for r < h, else 0 (truncated at the support)
};

/// How the constraints used at an evaluation point are chosen.
enum class MlsNeighbours {
  radius,  ///< every constraint within the support radius h
  knn,     ///< the k nearest constraints; h = 1.01 x the distance of the k-th
};

/// The terms of the fit, in d = (p - x) / h.
enum class MlsBasis {
  polynomial,  ///< the monomials of degree <= MlsOptions::degree: 1, 4 or 10 terms
  /// Degree 1 plus |d|^2 (5 terms): an algebraic sphere (Guennebaud and Gross 2007, APSS).
  /// A plane fitted to a curved patch lies inside a convex surface (outside a concave one) by
  /// about (k1 + k2) E_w[s^2] / 4 (s the constraints' distance along the surface, k1, k2 the
  /// principal curvatures), so the linear zero set shrinks by O(h^2 k); the |d|^2 term absorbs the
  /// mean-curvature part of it (docs/geometry.md: the bias measured on spheres, tori and scans).
  /// Only degree 1 changes: degree 2 spans |d|^2 already, degree 0 (a weighted mean) has no
  /// gradient to pair it with.
  sphere,
};

/// Options of mls_evaluate / mls_implicit_grid.
struct MlsOptions {
  int degree = 1;                             // polynomial degree: 0 (1 term), 1 (4), 2 (10)
  MlsBasis basis = MlsBasis::sphere;          // degree 1: plane (polynomial) or algebraic sphere
  MlsWeight weight = MlsWeight::wendland;     // weight function theta
  MlsNeighbours neighbours = MlsNeighbours::radius;  // radius or k-nearest neighbourhoods
  double radius = 0.0;      // support h for radius mode; 0: auto, see resolve_mls_radius
  double radius_spacing_factor = 5.0;  // auto radius: max(factor x point spacing, 2 voxels)
  int k = 40;               // neighbours for knn mode
  int min_neighbours = 0;   // fewer constraints with positive weight -> outside value; 0: 2 x the
                            // degree's polynomial terms (8 for degree 1, either basis)
  double regularisation = 1e-3;  // ridge weight on the non-constant terms, relative to sum(w)
  double outside_value = 0.0;    // magnitude of the outside value; 0: the support radius h
  bool narrow_band = true;  // evaluate only blocks near the input points (else every vertex)
  double band_voxels = 3.0; // band half-width: blocks within this many voxels of an input point
  int block_size = 4;       // narrow-band block side in vertices (2..32)
};

/// The number of polynomial terms of a basis degree (1, 4 or 10).
int mls_basis_size(int degree);
/// The number of terms the fit of `options` uses (1, 4, 5 or 10).
int mls_basis_size(const MlsOptions& options);

/// "polynomial", "sphere".
std::string to_string(MlsBasis basis);
MlsBasis parse_mls_basis(const std::string& name);  ///< throws std::invalid_argument
/// "wendland", "gaussian".
std::string to_string(MlsWeight weight);
MlsWeight parse_mls_weight(const std::string& name);  ///< throws std::invalid_argument
/// "radius", "knn".
std::string to_string(MlsNeighbours neighbours);
MlsNeighbours parse_mls_neighbours(const std::string& name);  ///< throws std::invalid_argument

/// The support radius radius-mode MLS uses for these constraints: options.radius when set, else
/// max(radius_spacing_factor x mean spacing of the zero constraints, 2 x voxel_size).
double resolve_mls_radius(const OffsetConstraints& constraints, const MlsOptions& options,
                          double voxel_size);

/// MLS values at query points: f(x) = b(0)^T a(x), a(x) = argmin sum_i theta(|p_i - x|)
/// (b((p_i - x) / h)^T a - f_i)^2 + lambda sum_{t > 0} a_t^2 (b the basis of MlsBasis), with lambda = regularisation x
/// sum_i theta_i, so coplanar or duplicate neighbourhoods stay well posed (never NaN).
/// A point with fewer than min_neighbours constraints of positive weight gets the outside value:
/// outside_value x sign(sum (x - p) . n) over the zero constraints p within the support (normal
/// n = direction to its outer offset), or over the 8 nearest zero constraints when none is
/// within it, i.e. positive outside the object and negative inside, so no zero crossing is
/// created away from the data. OpenMP over queries.
/// `queries` M x 3 (world). `voxel_size` only matters for the automatic radius (pass the grid's).
/// Returns M values (units of length; negative inside). Throws std::invalid_argument for bad
/// options or constraints that are not 3N rows from make_offset_constraints.
Eigen::VectorXd mls_evaluate(const OffsetConstraints& constraints, const Points& queries,
                             const MlsOptions& options, double voxel_size);

/// Timing and size report of mls_implicit_grid.
struct MlsGridStats {
  double radius = 0;                 ///< support radius used (radius mode) or 0 (knn)
  std::int64_t active_blocks = 0;    ///< narrow-band blocks evaluated
  std::int64_t total_blocks = 0;     ///< blocks in the grid
  std::int64_t evaluated_vertices = 0;
  std::int64_t outside_vertices = 0; ///< evaluated vertices that got the outside value
};

namespace detail {
struct MlsContext;
}

/// The MLS implicit function of a set of constraints, set up once (kd-trees over the constraints,
/// the support radius) and evaluated on any number of boxes of a grid: the bricks of a large grid,
/// or the whole grid at once. A vertex's value depends only on its position and the constraints
/// (sums run in constraint order), so bricks that share vertices give them identical values.
class MlsImplicit {
 public:
  /// `constraints` must outlive the object. `voxel_size` only matters for the automatic radius.
  /// Throws as mls_evaluate.
  MlsImplicit(const OffsetConstraints& constraints, const MlsOptions& options, double voxel_size);
  ~MlsImplicit();
  MlsImplicit(MlsImplicit&&) noexcept;
  MlsImplicit& operator=(MlsImplicit&&) noexcept;

  /// Support radius in use (radius mode).
  double radius() const;

  /// The sign-only outside value at x (see mls_evaluate).
  double outside_value(const Eigen::Vector3d& x) const;

  /// MLS on the vertices first + [0, count) (global indices of `grid`) as a SparseGrid holding
  /// that box; the narrow band, tiles and support flags as for mls_implicit_grid. `stats`, when
  /// given, is added to (not reset). Without `tile_values`, for callers that mesh only cells with
  /// a supported corner (marching_cubes_keyed's default), no k-nearest query is made: tiles hold
  /// NaN, and an unsupported vertex takes its sign from the zero constraints within
  /// 1.5 h + 2 voxels (NaN when there are none; such a vertex is no corner of a meshed cell).
  /// Throws std::invalid_argument for a box outside the grid.
  SparseGrid evaluate_box(const Grid3& grid, const Eigen::Vector3i& first, const Eigen::Vector3i& count,
                          MlsGridStats* stats = nullptr, bool tile_values = true) const;

 private:
  std::unique_ptr<detail::MlsContext> ctx_;
};

/// MLS on the vertices of `grid`. With options.narrow_band, only the blocks whose box lies
/// within band_voxels x voxel_size of an input point (a zero constraint) are evaluated, which
/// covers every cell the zero set crosses; the others become tiles holding the outside value of
/// their centre. Without it every block is evaluated. Vertices with fewer than min_neighbours
/// constraints hold the outside value and are marked unsupported (SparseGrid::supported).
/// Throws as mls_evaluate.
SparseGrid mls_implicit_grid(const OffsetConstraints& constraints, const Grid3& grid,
                             const MlsOptions& options, MlsGridStats* stats = nullptr);

}  // namespace vc3d::geometry
