// MLS implicit function on a narrow band. Written here (no kept library offers MLS with offset
// constraints and a 0/1/2 basis on a grid); neighbours come from nanoflann's kd-tree.
#include "vc3d/geometry/mls_implicit.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Cholesky>

#include "kd_tree.h"

namespace vc3d::geometry {
namespace detail {


struct MlsContext {
  const OffsetConstraints* c = nullptr;
  Eigen::Index n = 0;            // input points (constraints are 3n)
  std::unique_ptr<detail::KdTree> all;   // over the 3n constraints
  Points zero_points;            // the n zero constraints
  Points zero_normals;           // their orientation (outer offset direction)
  std::unique_ptr<detail::KdTree> zeros;
  MlsOptions o;
  double h = 0;        // radius-mode support
  double outside = 0;  // outside magnitude
  int min_nb = 1;
  int terms = 1;
};

}  // namespace detail

namespace {

using Context = detail::MlsContext;

template <int M>
inline void basis(const Eigen::Vector3d& d, Eigen::Matrix<double, M, 1>& b) {
  b(0) = 1.0;
  if constexpr (M >= 4) {
    b(1) = d.x();
    b(2) = d.y();
    b(3) = d.z();
  }
  if constexpr (M == 5) b(4) = d.squaredNorm();  // the algebraic sphere's isotropic term
  if constexpr (M >= 10) {
    b(4) = d.x() * d.x();
    b(5) = d.y() * d.y();
    b(6) = d.z() * d.z();
    b(7) = d.x() * d.y();
    b(8) = d.x() * d.z();
    b(9) = d.y() * d.z();
  }
}

inline double weight(MlsWeight kind, double r) {  // r = distance / h
  if (r >= 1.0) return 0.0;
  if (kind == MlsWeight::wendland) {
    const double s = 1.0 - r;
    return s * s * s * s * (4.0 * r + 1.0);
  }
  return std::exp(-4.0 * r * r);
}

// Sign of the outside value: the sum of (x - p_j) . n_j over the kOutsideVotes nearest zero
// constraints (a smoothed version of Hoppe et al.'s nearest-tangent-plane sign, which is
// undecided where x lies in the plane of its nearest point, e.g. beside a cube's edge).
constexpr std::size_t kOutsideVotes = 8;

double outside_value(const Context& ctx, const Eigen::Vector3d& x) {
  std::size_t idx[kOutsideVotes];
  double d2[kOutsideVotes];
  const std::size_t k = std::min<std::size_t>(kOutsideVotes, std::size_t(ctx.zero_points.rows()));
  nanoflann::KNNResultSet<double, std::size_t> result(k);
  result.init(idx, d2);
  ctx.zeros->find(result, x.data());
  double side = 0;
  for (std::size_t t = 0; t < result.size(); ++t)
    side += (x - ctx.zero_points.row(idx[t]).transpose()).dot(ctx.zero_normals.row(idx[t]).transpose());
  return side >= 0 ? ctx.outside : -ctx.outside;
}

struct Scratch {
  std::vector<std::pair<std::size_t, double>> matches;
  std::vector<std::size_t> idx;
  std::vector<double> d2;
};

template <int M>
double solve(const Context& ctx, const Eigen::Vector3d& x, double h, const std::size_t* idx,
             const double* d2, std::size_t count, bool& outside) {
  Eigen::Matrix<double, M, M> A = Eigen::Matrix<double, M, M>::Zero();
  Eigen::Matrix<double, M, 1> rhs = Eigen::Matrix<double, M, 1>::Zero(), b;
  double wsum = 0, wf = 0;
  int used = 0;
  const double inv_h = 1.0 / h;
  for (std::size_t t = 0; t < count; ++t) {
    const double w = weight(ctx.o.weight, std::sqrt(d2[t]) * inv_h);
    if (!(w > 0)) continue;
    const Eigen::Index i = static_cast<Eigen::Index>(idx[t]);
    const Eigen::Vector3d d = (ctx.c->points.row(i).transpose() - x) * inv_h;
    basis<M>(d, b);
    const double f = ctx.c->values(i);
    A.noalias() += (w * b) * b.transpose();
    rhs.noalias() += (w * f) * b;
    wsum += w;
    wf += w * f;
    ++used;
  }
  if (used < ctx.min_nb || !(wsum > 0)) {
    outside = true;
    return 0.0;
  }
  outside = false;
  if constexpr (M == 1) {
    return wf / wsum;
  } else {
    for (int t = 1; t < M; ++t) A(t, t) += ctx.o.regularisation * wsum;
    const Eigen::Matrix<double, M, 1> a = A.ldlt().solve(rhs);
    if (std::isfinite(a(0))) return a(0);
    return wf / wsum;  // numerically failed system: fall back to the degree-0 estimate
  }
}

// `candidates` (radius mode, optional): a superset of the constraints within h of x, sorted by
// index (one kd-tree query per narrow-band block instead of one per vertex).
// `far_reach` (> 0, candidates given): an unsupported vertex with no zero constraint within the
// support takes its sign from the zero constraints within far_reach, and NaN when there are none
// (no k-nearest query); 0: from the kOutsideVotes nearest zero constraints.
double evaluate_one(const Context& ctx, const Eigen::Vector3d& x, Scratch& s, bool& outside,
                    const std::vector<std::size_t>* candidates = nullptr, double far_reach = 0,
                    const std::vector<std::size_t>* far_zeros = nullptr) {
  double far_side = 0;
  bool far_voted = false;
  const std::size_t* idx;
  const double* d2;
  std::size_t count;
  double h;
  if (candidates && ctx.o.neighbours == MlsNeighbours::radius) {
    s.idx.clear();
    s.d2.clear();
    const double h2 = ctx.h * ctx.h;
    const double* p = ctx.c->points.data();
    for (const std::size_t i : *candidates) {
      const double dx = p[3 * i] - x.x(), dy = p[3 * i + 1] - x.y(), dz = p[3 * i + 2] - x.z();
      const double dd = dx * dx + dy * dy + dz * dz;
      if (dd < h2) {
        s.idx.push_back(i);
        s.d2.push_back(dd);
      }
    }
    h = ctx.h;
  } else if (ctx.o.neighbours == MlsNeighbours::radius) {
    ctx.all->radius(x.data(), ctx.h, s.matches);
    s.idx.resize(s.matches.size());
    s.d2.resize(s.matches.size());
    for (std::size_t t = 0; t < s.matches.size(); ++t) {
      s.idx[t] = s.matches[t].first;
      s.d2[t] = s.matches[t].second;
    }
    h = ctx.h;
  } else {
    ctx.all->knn(x.data(), static_cast<std::size_t>(ctx.o.k), s.idx, s.d2);
    const double far = s.d2.empty() ? 0.0 : std::sqrt(s.d2.back());
    h = std::max(1.01 * far, 1e-12 * (1.0 + x.norm()));
  }
  idx = s.idx.data();
  d2 = s.d2.data();
  count = s.idx.size();
  double v;
  switch (ctx.terms) {
    case 1: v = solve<1>(ctx, x, h, idx, d2, count, outside); break;
    case 4: v = solve<4>(ctx, x, h, idx, d2, count, outside); break;
    case 5: v = solve<5>(ctx, x, h, idx, d2, count, outside); break;
    default: v = solve<10>(ctx, x, h, idx, d2, count, outside); break;
  }
  if (outside) {
    // Sign from the zero constraints within the support when there are some (no query needed),
    // else from the kOutsideVotes nearest ones.
    double side = 0;
    bool voted = false;
    for (std::size_t t = 0; t < count; ++t) {
      const Eigen::Index i = static_cast<Eigen::Index>(idx[t]);
      if (i >= ctx.n) continue;
      side += (x - ctx.zero_points.row(i).transpose()).dot(ctx.zero_normals.row(i).transpose());
      voted = true;
    }
    if (!voted && far_reach > 0 && far_zeros) {
      const double far2 = far_reach * far_reach;
      const double* p = ctx.c->points.data();
      for (const std::size_t i : *far_zeros) {
        const double dx = p[3 * i] - x.x(), dy = p[3 * i + 1] - x.y(), dz = p[3 * i + 2] - x.z();
        if (dx * dx + dy * dy + dz * dz >= far2) continue;
        far_side -= dx * ctx.zero_normals(Eigen::Index(i), 0) + dy * ctx.zero_normals(Eigen::Index(i), 1) +
                    dz * ctx.zero_normals(Eigen::Index(i), 2);
        far_voted = true;
      }
    }
    if (voted) v = side >= 0 ? ctx.outside : -ctx.outside;
    else if (far_reach > 0) v = far_voted ? (far_side >= 0 ? ctx.outside : -ctx.outside) : std::numeric_limits<double>::quiet_NaN();
    else v = outside_value(ctx, x);
  }
  return v;
}

void check_options(const MlsOptions& o) {
  auto fail = [](const std::string& what, const std::string& value, const std::string& expected) {
    throw std::invalid_argument("MLS options: " + what + " = " + value + "; expected " + expected);
  };
  if (o.degree < 0 || o.degree > 2) fail("degree", std::to_string(o.degree), "0, 1 or 2");
  if (o.basis != MlsBasis::polynomial && o.basis != MlsBasis::sphere)
    fail("basis", std::to_string(int(o.basis)), "polynomial or sphere");
  if (!(o.radius >= 0) || !std::isfinite(o.radius)) fail("radius", std::to_string(o.radius), ">= 0");
  if (!(o.radius_spacing_factor > 0)) fail("radius_spacing_factor", std::to_string(o.radius_spacing_factor), "> 0");
  if (o.k < 1 || o.k > 10000) fail("k", std::to_string(o.k), "[1, 10000]");
  if (o.min_neighbours < 0) fail("min_neighbours", std::to_string(o.min_neighbours), ">= 0");
  if (!(o.regularisation >= 0) || !std::isfinite(o.regularisation))
    fail("regularisation", std::to_string(o.regularisation), ">= 0");
  if (!(o.outside_value >= 0) || !std::isfinite(o.outside_value))
    fail("outside_value", std::to_string(o.outside_value), ">= 0");
  if (!(o.band_voxels >= 1) || !std::isfinite(o.band_voxels))
    fail("band_voxels", std::to_string(o.band_voxels), ">= 1");
  if (o.block_size < 2 || o.block_size > 32) fail("block_size", std::to_string(o.block_size), "[2, 32]");
}

void check_constraints(const OffsetConstraints& c) {
  const Eigen::Index rows = c.points.rows();
  if (rows < 3 || rows % 3 != 0 || c.values.size() != rows || c.epsilon.size() != rows / 3)
    throw std::invalid_argument("MLS: constraints have " + std::to_string(rows) + " points, " +
                                std::to_string(c.values.size()) + " values and " +
                                std::to_string(c.epsilon.size()) +
                                " epsilons; expected 3N, 3N and N (make_offset_constraints)");
  if (!c.points.allFinite() || !c.values.allFinite())
    throw std::invalid_argument("MLS: constraints contain non-finite values");
}

std::unique_ptr<Context> make_context(const OffsetConstraints& c, const MlsOptions& o,
                                      double voxel_size) {
  check_options(o);
  check_constraints(c);
  auto ctx = std::make_unique<Context>();
  ctx->c = &c;
  ctx->o = o;
  ctx->n = c.points.rows() / 3;
  ctx->terms = mls_basis_size(o);
  ctx->min_nb = o.min_neighbours > 0 ? o.min_neighbours : 2 * mls_basis_size(o.degree);
  ctx->h = resolve_mls_radius(c, o, voxel_size);
  ctx->outside = o.outside_value > 0 ? o.outside_value : ctx->h;
  ctx->all = std::make_unique<detail::KdTree>(c.points);
  ctx->zero_points = c.points.topRows(ctx->n);
  ctx->zero_normals.resize(ctx->n, 3);
  for (Eigen::Index i = 0; i < ctx->n; ++i) {
    const Eigen::RowVector3d d = c.points.row(ctx->n + i) - c.points.row(i);
    const double len = d.norm();
    if (!(len > 0))
      throw std::invalid_argument("MLS: constraint " + std::to_string(i) +
                                  " has its outer offset point on its surface point (no offset "
                                  "direction); expected points p, p + eps n, p - eps n with eps n != 0 "
                                  "(make_offset_constraints)");
    ctx->zero_normals.row(i) = d / len;
  }
  ctx->zeros = std::make_unique<detail::KdTree>(ctx->zero_points);
  return ctx;
}

}  // namespace

int mls_basis_size(int degree) {
  switch (degree) {
    case 0: return 1;
    case 1: return 4;
    case 2: return 10;
    default:
      throw std::invalid_argument("mls_basis_size: degree = " + std::to_string(degree) +
                                  "; expected 0, 1 or 2");
  }
}

int mls_basis_size(const MlsOptions& options) {
  const int terms = mls_basis_size(options.degree);
  return options.degree == 1 && options.basis == MlsBasis::sphere ? terms + 1 : terms;
}

std::string to_string(MlsBasis basis) { return basis == MlsBasis::sphere ? "sphere" : "polynomial"; }

MlsBasis parse_mls_basis(const std::string& name) {
  if (name == "polynomial") return MlsBasis::polynomial;
  if (name == "sphere") return MlsBasis::sphere;
  throw std::invalid_argument("MLS basis '" + name + "'; expected polynomial or sphere");
}

std::string to_string(MlsWeight weight) { return weight == MlsWeight::gaussian ? "gaussian" : "wendland"; }

MlsWeight parse_mls_weight(const std::string& name) {
  if (name == "wendland") return MlsWeight::wendland;
  if (name == "gaussian") return MlsWeight::gaussian;
  throw std::invalid_argument("MLS weight '" + name + "'; expected wendland or gaussian");
}

std::string to_string(MlsNeighbours neighbours) { return neighbours == MlsNeighbours::knn ? "knn" : "radius"; }

MlsNeighbours parse_mls_neighbours(const std::string& name) {
  if (name == "radius") return MlsNeighbours::radius;
  if (name == "knn") return MlsNeighbours::knn;
  throw std::invalid_argument("MLS neighbours '" + name + "'; expected radius or knn");
}

double resolve_mls_radius(const OffsetConstraints& constraints, const MlsOptions& options,
                          double voxel_size) {
  if (options.radius > 0) return options.radius;
  const Eigen::Index n = constraints.points.rows() / 3;
  const double spacing = mean_point_spacing(constraints.points.topRows(n));
  double h = std::max(options.radius_spacing_factor * spacing, 2.0 * voxel_size);
  if (!(h > 0)) h = std::max(4.0 * constraints.initial_epsilon, 1e-9);
  return h;
}

Eigen::VectorXd mls_evaluate(const OffsetConstraints& constraints, const Points& queries,
                             const MlsOptions& options, double voxel_size) {
  const auto ctx = make_context(constraints, options, voxel_size);
  if (!queries.allFinite()) throw std::invalid_argument("mls_evaluate: queries has non-finite values");
  Eigen::VectorXd out(queries.rows());
#pragma omp parallel
  {
    Scratch s;
#pragma omp for schedule(dynamic, 64)
    for (Eigen::Index q = 0; q < queries.rows(); ++q) {
      bool outside;
      out(q) = evaluate_one(*ctx, queries.row(q).transpose(), s, outside);
    }
  }
  return out;
}

MlsImplicit::MlsImplicit(const OffsetConstraints& constraints, const MlsOptions& options,
                         double voxel_size)
    : ctx_(make_context(constraints, options, voxel_size)) {}
MlsImplicit::~MlsImplicit() = default;
MlsImplicit::MlsImplicit(MlsImplicit&&) noexcept = default;
MlsImplicit& MlsImplicit::operator=(MlsImplicit&&) noexcept = default;

double MlsImplicit::radius() const { return ctx_->h; }

double MlsImplicit::outside_value(const Eigen::Vector3d& x) const {
  return geometry::outside_value(*ctx_, x);
}

SparseGrid MlsImplicit::evaluate_box(const Grid3& grid, const Eigen::Vector3i& first,
                                     const Eigen::Vector3i& count, MlsGridStats* stats,
                                     bool tile_values) const {
  if (grid.cells.minCoeff() < 1 || !(grid.voxel_size > 0))
    throw std::invalid_argument("MlsImplicit::evaluate_box: grid has cells (" +
                                std::to_string(grid.cells.x()) + ", " + std::to_string(grid.cells.y()) +
                                ", " + std::to_string(grid.cells.z()) + ") and voxel size " +
                                std::to_string(grid.voxel_size) + "; expected >= 1 and > 0");
  const Eigen::Vector3i nv_grid = grid.vertices();
  for (int a = 0; a < 3; ++a)
    if (first[a] < 0 || count[a] < 1 || first[a] + count[a] > nv_grid[a])
      throw std::invalid_argument("MlsImplicit::evaluate_box: vertex box [" + std::to_string(first[a]) +
                                  ", " + std::to_string(first[a] + count[a]) + ") on axis " +
                                  std::to_string(a) + " is outside the grid's " +
                                  std::to_string(nv_grid[a]) + " vertices");
  const Context& c = *ctx_;
  const MlsOptions& options = c.o;
  SparseGrid out;
  out.grid = grid;
  out.first = first;
  out.count = count;
  const int B = options.block_size;
  out.block_size = B;
  const Eigen::Vector3i nv = count;
  for (int a = 0; a < 3; ++a) out.blocks[a] = (nv[a] + B - 1) / B;
  const std::int64_t nblocks = std::int64_t(out.blocks.x()) * out.blocks.y() * out.blocks.z();
  out.block_slot.assign(nblocks, -1);
  out.tile_value.assign(nblocks, 0.0);
  auto vertex = [&](int a, int local) { return first[a] + local; };
  auto position = [&](int i, int j, int k) { return grid.position(vertex(0, i), vertex(1, j), vertex(2, k)); };

  // Band: blocks whose box (in vertex space) lies within band_voxels of an input point.
  const double band = options.band_voxels * grid.voxel_size;
  std::vector<std::uint8_t> active(nblocks, options.narrow_band ? 0 : 1);
  if (options.narrow_band) {
    // Zero constraints near the box only (a brick sees the points of its neighbourhood).
    const Eigen::Vector3d box_lo = grid.position(first.x(), first.y(), first.z()) -
                                   Eigen::Vector3d::Constant(band);
    const Eigen::Vector3d box_hi =
        grid.position(first.x() + nv.x() - 1, first.y() + nv.y() - 1, first.z() + nv.z() - 1) +
        Eigen::Vector3d::Constant(band);
    const Points& p = c.c->points;
    for (Eigen::Index i = 0; i < c.n; ++i) {
      if ((p.row(i).transpose().array() < box_lo.array()).any() ||
          (p.row(i).transpose().array() > box_hi.array()).any())
        continue;  // the band ball misses the box
      int lo[3], hi[3];
      for (int a = 0; a < 3; ++a) {
        const double u0 = (p(i, a) - band - grid.origin[a]) / grid.voxel_size - first[a];
        const double u1 = (p(i, a) + band - grid.origin[a]) / grid.voxel_size - first[a];
        lo[a] = std::max(0, int(std::floor(u0))) / B;
        hi[a] = std::min(nv[a] - 1, int(std::ceil(u1))) / B;
      }
      for (int z = lo[2]; z <= hi[2]; ++z)
        for (int y = lo[1]; y <= hi[1]; ++y)
          for (int x = lo[0]; x <= hi[0]; ++x)
            active[(std::int64_t(z) * out.blocks.y() + y) * out.blocks.x() + x] = 1;
    }
  }
  std::vector<std::int64_t> active_list;
  for (std::int64_t b = 0; b < nblocks; ++b) {
    if (active[b]) {
      out.block_slot[b] = static_cast<std::int32_t>(active_list.size());
      active_list.push_back(b);
    }
  }
  const std::int64_t per_block = std::int64_t(B) * B * B;
  out.values.assign(active_list.size() * per_block, 0.0);
  out.supported.assign(active_list.size() * per_block, 0);
  std::int64_t outside_count = 0;
  const std::int64_t total = std::int64_t(active_list.size()) * per_block;
  // One kd-tree query per block gathers the constraints within h of any of its vertices.
  // Without tile values (meshing supported cells only), the vertices that matter lie within
  // far_reach of a zero constraint: a cell's corner is within a voxel diagonal of a supported
  // vertex, which is within h of a constraint, which is within eps <= h / 2 of a zero one.
  const double far_reach = tile_values ? 0.0 : 1.5 * c.h + 2.0 * grid.voxel_size;
  const double half_diagonal = 0.5 * std::sqrt(3.0) * (B - 1) * grid.voxel_size;
  const double block_reach = c.h + half_diagonal;
  const bool gather = options.neighbours == MlsNeighbours::radius;
#pragma omp parallel reduction(+ : outside_count)
  {
    Scratch s;
    std::vector<std::pair<std::size_t, double>> matches;
    std::vector<std::size_t> candidates, far_zeros;
#pragma omp for schedule(dynamic, 4)
    for (std::int64_t a = 0; a < std::int64_t(active_list.size()); ++a) {
      const std::int64_t b = active_list[a];
      const int bx = int(b % out.blocks.x()), by = int((b / out.blocks.x()) % out.blocks.y()),
                bz = int(b / (std::int64_t(out.blocks.x()) * out.blocks.y()));
      if (gather) {
        const Eigen::Vector3d centre = position(bx * B, by * B, bz * B) +
                                       0.5 * (B - 1) * grid.voxel_size * Eigen::Vector3d::Ones();
        c.all->radius(centre.data(), block_reach, matches);
        candidates.resize(matches.size());
        for (std::size_t t = 0; t < matches.size(); ++t) candidates[t] = matches[t].first;
        // Index order: the sums run in the same order in every block (and brick) that holds a
        // vertex, so a vertex's value does not depend on how the grid was cut.
        std::sort(candidates.begin(), candidates.end());
        if (far_reach > 0) {
          c.zeros->radius(centre.data(), far_reach + half_diagonal, matches);
          far_zeros.resize(matches.size());
          for (std::size_t t = 0; t < matches.size(); ++t) far_zeros[t] = matches[t].first;
          std::sort(far_zeros.begin(), far_zeros.end());
        }
      }
      for (int local = 0; local < per_block; ++local) {
        const std::int64_t t = a * per_block + local;
        const int i = bx * B + local % B, j = by * B + (local / B) % B, k = bz * B + local / (B * B);
        if (i >= nv.x() || j >= nv.y() || k >= nv.z()) {
          out.values[t] = c.outside;  // past the box's last vertex: never read
          continue;
        }
        bool outside;
        out.values[t] = evaluate_one(c, position(i, j, k), s, outside, gather ? &candidates : nullptr,
                                     gather ? far_reach : 0.0, gather ? &far_zeros : nullptr);
        out.supported[t] = outside ? 0 : 1;
        outside_count += outside ? 1 : 0;
      }
    }
  }
  // Tiles: the outside value of the block centre.
#pragma omp parallel for schedule(dynamic, 64)
  for (std::int64_t b = 0; b < nblocks; ++b) {
    if (out.block_slot[b] >= 0) continue;
    if (!tile_values) {
      out.tile_value[b] = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    const int bx = int(b % out.blocks.x()), by = int((b / out.blocks.x()) % out.blocks.y()),
              bz = int(b / (std::int64_t(out.blocks.x()) * out.blocks.y()));
    const Eigen::Vector3d centre = position(bx * B, by * B, bz * B) +
                                   0.5 * (B - 1) * grid.voxel_size * Eigen::Vector3d::Ones();
    out.tile_value[b] = geometry::outside_value(c, centre);
  }
  if (stats) {
    stats->radius = options.neighbours == MlsNeighbours::radius ? c.h : 0.0;
    stats->active_blocks += static_cast<std::int64_t>(active_list.size());
    stats->total_blocks += nblocks;
    stats->evaluated_vertices += total;
    stats->outside_vertices += outside_count;
  }
  return out;
}

SparseGrid mls_implicit_grid(const OffsetConstraints& constraints, const Grid3& grid,
                             const MlsOptions& options, MlsGridStats* stats) {
  if (grid.cells.minCoeff() < 1 || !(grid.voxel_size > 0))
    throw std::invalid_argument("mls_implicit_grid: grid has cells (" +
                                std::to_string(grid.cells.x()) + ", " + std::to_string(grid.cells.y()) +
                                ", " + std::to_string(grid.cells.z()) + ") and voxel size " +
                                std::to_string(grid.voxel_size) + "; expected >= 1 and > 0");
  if (stats) *stats = MlsGridStats{};
  const MlsImplicit mls(constraints, options, grid.voxel_size);
  return mls.evaluate_box(grid, Eigen::Vector3i::Zero(), grid.vertices(), stats);
}

}  // namespace vc3d::geometry
