// The CGAL mesher, normal estimation and the reference methods on analytic shapes; the bunny
// pipeline at the target setting.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <vector>

#include <Eigen/Geometry>
#include <boost/test/unit_test.hpp>

#include "test_util.h"
#include "time_bound.h"
#include "vc3d/geometry/mesh_quality.h"
#include "vc3d/geometry/offset_constraints.h"
#include "vc3d/geometry/ply_io.h"
#include "vc3d/geometry/reconstruct.h"

using namespace vc3d::geometry;

namespace {

double worst_radius_error(const TriangleMesh& m, double r) {
  double worst = 0;
  for (Eigen::Index v = 0; v < m.vertices.rows(); ++v) worst = std::max(worst, std::abs(m.vertices.row(v).norm() - r));
  return worst;
}

// A torus (major R, minor r) around z with outward normals.
PointCloud sample_torus(int n, double R, double r, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 2 * M_PI), accept(0, 1);
  PointCloud c;
  c.points.resize(n, 3);
  c.normals.resize(n, 3);
  for (int i = 0; i < n;) {
    const double a = u(rng), b = u(rng);
    if (accept(rng) > (R + r * std::cos(b)) / (R + r)) continue;  // area-uniform
    const Eigen::RowVector3d nrm(std::cos(b) * std::cos(a), std::cos(b) * std::sin(a), std::sin(b));
    c.points.row(i) = Eigen::RowVector3d(R * std::cos(a), R * std::sin(a), 0) + r * nrm;
    c.normals.row(i) = nrm;
    ++i;
  }
  return c;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(reconstruct_suite)

BOOST_AUTO_TEST_CASE(cgal_mesher_on_the_sphere_is_adaptive_and_accurate) {
  const PointCloud cloud = test::sample_sphere(4000, 1.0, Eigen::Vector3d::Zero(), 40);
  ReconstructOptions o;
  o.resolution = 40;
  o.mesher = Mesher::cgal;
  const Reconstruction r = reconstruct(cloud, o);
  BOOST_TEST(r.mesh.faces.rows() > 200);
  BOOST_TEST(worst_radius_error(r.mesh, 1.0) < 0.5 * r.grid.voxel_size);
  BOOST_TEST(count_boundary_edges(r.mesh) == 0);
  BOOST_TEST(mesh_signed_volume(r.mesh) > 0);
  // The same function through marching cubes needs more triangles for the sphere.
  o.mesher = Mesher::marching_cubes;
  const Reconstruction mc = reconstruct(cloud, o);
  BOOST_TEST(r.mesh.faces.rows() < mc.mesh.faces.rows());
}

BOOST_AUTO_TEST_CASE(cgal_mesher_is_coarser_on_flat_faces) {
  // On a cube, facets on the flat faces are larger than near the rounded edges.
  const PointCloud cloud = test::sample_box(12000, {-0.5, -0.5, -0.5}, {0.5, 0.5, 0.5}, 41);
  ReconstructOptions o;
  o.resolution = 40;
  o.mesher = Mesher::cgal;
  o.cgal_mesher.radius_bound = 6.0;
  const Reconstruction r = reconstruct(cloud, o);
  double flat = 0, edge = 0;
  int nflat = 0, nedge = 0;
  for (Eigen::Index f = 0; f < r.mesh.faces.rows(); ++f) {
    const Eigen::Vector3d a = r.mesh.vertices.row(r.mesh.faces(f, 0)).transpose();
    const Eigen::Vector3d b = r.mesh.vertices.row(r.mesh.faces(f, 1)).transpose();
    const Eigen::Vector3d c = r.mesh.vertices.row(r.mesh.faces(f, 2)).transpose();
    const Eigen::Vector3d m = (a + b + c) / 3;
    const double area = 0.5 * (b - a).cross(c - a).norm();
    const Eigen::Vector3d q = m.cwiseAbs();
    std::array<double, 3> s = {q.x(), q.y(), q.z()};
    std::sort(s.begin(), s.end());
    if (s[1] < 0.3) { flat += area; ++nflat; }        // face centre region
    else if (s[1] > 0.45) { edge += area; ++nedge; }  // near an edge
  }
  BOOST_TEST(nflat > 0);
  BOOST_TEST(nedge > 0);
  BOOST_TEST(flat / nflat > 1.5 * (edge / nedge));
}

BOOST_AUTO_TEST_CASE(estimated_normals_are_oriented_outwards) {
  PointCloud cloud = test::sample_sphere(3000, 1.0, Eigen::Vector3d(0.5, 0, 0), 42);
  const Points n = estimate_normals(cloud.points);
  const double agree = (n.array() * cloud.normals.array()).rowwise().sum().minCoeff();
  BOOST_TEST(agree > 0.9);  // every normal within about 25 degrees of the true outward one
  // The torus (non-convex) as well: the orientation propagates around the hole.
  const PointCloud torus = sample_torus(6000, 1.0, 0.35, 43);
  const Points nt = estimate_normals(torus.points);
  const double wrong = ((nt.array() * torus.normals.array()).rowwise().sum() < 0).cast<double>().mean();
  BOOST_TEST(wrong < 0.01);
  BOOST_CHECK_THROW(estimate_normals(Points::Zero(2, 3)), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(pipeline_without_normals_and_on_a_torus) {
  PointCloud torus = sample_torus(8000, 1.0, 0.35, 44);
  torus.normals.resize(0, 3);
  ReconstructOptions o;
  o.resolution = 48;
  const Reconstruction r = reconstruct(torus, o);
  BOOST_TEST(r.normals_estimated);
  BOOST_TEST(count_boundary_edges(r.mesh) == 0);
  // Genus 1: V - E + F = 0.
  const std::int64_t v = r.mesh.vertices.rows(), f = r.mesh.faces.rows();
  BOOST_TEST(v - 3 * f / 2 + f == 0);
  const double volume = 2 * M_PI * M_PI * 1.0 * 0.35 * 0.35;
  BOOST_TEST(std::abs(mesh_signed_volume(r.mesh) / volume - 1) < 0.03);
}

BOOST_AUTO_TEST_CASE(trim_removes_surface_away_from_the_data) {
  // An open hemisphere: MLS closes it with a sheet far from the points; trimming removes it.
  const PointCloud sphere = test::sample_sphere(6000, 1.0, Eigen::Vector3d::Zero(), 47);
  PointCloud half;
  std::vector<Eigen::Index> keep;
  for (Eigen::Index i = 0; i < sphere.points.rows(); ++i)
    if (sphere.points(i, 2) > 0) keep.push_back(i);
  half.points.resize(keep.size(), 3);
  half.normals.resize(keep.size(), 3);
  for (std::size_t t = 0; t < keep.size(); ++t) {
    half.points.row(t) = sphere.points.row(keep[t]);
    half.normals.row(t) = sphere.normals.row(keep[t]);
  }
  ReconstructOptions o;
  o.resolution = 40;
  o.trim_factor = 0;
  o.marching_cubes.mesh_tiles = true;  // the sign rule closes the hemisphere
  const Reconstruction closed = reconstruct(half, o);
  ReconstructOptions d;
  d.resolution = 40;
  const Reconstruction defaults = reconstruct(half, d);
  o.trim_factor = 1.5;
  const Reconstruction trimmed = reconstruct(half, o);
  BOOST_TEST(trimmed.mesh.faces.rows() < closed.mesh.faces.rows());
  BOOST_TEST(count_boundary_edges(trimmed.mesh) > 0);
  // The defaults (no tiles meshed, trimmed) leave the hemisphere open too.
  BOOST_TEST(count_boundary_edges(defaults.mesh) > 0);
  const double limit = 1.5 * std::max(mean_point_spacing(half.points), trimmed.grid.voxel_size);
  for (Eigen::Index f = 0; f < trimmed.mesh.faces.rows(); ++f) {
    const Eigen::RowVector3d c = (trimmed.mesh.vertices.row(trimmed.mesh.faces(f, 0)) +
                                  trimmed.mesh.vertices.row(trimmed.mesh.faces(f, 1)) +
                                  trimmed.mesh.vertices.row(trimmed.mesh.faces(f, 2))) / 3.0;
    double best = 1e300;
    for (Eigen::Index i = 0; i < half.points.rows(); ++i) best = std::min(best, (half.points.row(i) - c).norm());
    BOOST_TEST_REQUIRE(best <= limit);
  }
  // On a closed sphere only the random sampling's widest gaps lose faces (under 1%).
  const PointCloud full = test::sample_sphere(6000, 1.0, Eigen::Vector3d::Zero(), 48);
  o.trim_factor = 0;
  const Eigen::Index untrimmed = reconstruct(full, o).mesh.faces.rows();
  o.trim_factor = 3;
  const Reconstruction all = reconstruct(full, o);
  BOOST_TEST(all.mesh.faces.rows() > 0.99 * untrimmed);
  o.trim_factor = -1;
  BOOST_CHECK_THROW(reconstruct(full, o), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(other_scales) {
  // The same command at a scale of 1000 and of 1/1000: the result scales with the input.
  for (double scale : {1e-3, 1e3}) {
    PointCloud cloud = test::sample_sphere(3000, scale, Eigen::Vector3d(scale, 0, 0), 45);
    ReconstructOptions o;
    o.resolution = 32;
    const Reconstruction r = reconstruct(cloud, o);
    double worst = 0;
    for (Eigen::Index i = 0; i < r.mesh.vertices.rows(); ++i)
      worst = std::max(worst, std::abs((r.mesh.vertices.row(i) - Eigen::RowVector3d(scale, 0, 0)).norm() - scale));
    BOOST_TEST(worst < 0.5 * r.grid.voxel_size, "scale " << scale);
  }
}

BOOST_AUTO_TEST_CASE(reference_methods_on_a_sphere) {
  const PointCloud cloud = test::sample_sphere(5000, 1.0, Eigen::Vector3d::Zero(), 46);
  for (ReferenceMethod m : {ReferenceMethod::cgal_poisson, ReferenceMethod::pcl_greedy, ReferenceMethod::pcl_mls_greedy}) {
    const TriangleMesh mesh = reconstruct_reference(cloud, m);
    BOOST_TEST(mesh.faces.rows() > 100, to_string(m));
    BOOST_TEST(worst_radius_error(mesh, 1.0) < 0.05, to_string(m));
  }
  PointCloud no_normals = cloud;
  no_normals.normals.resize(0, 3);
  BOOST_CHECK_THROW(reconstruct_reference(no_normals, ReferenceMethod::cgal_poisson), std::invalid_argument);
  BOOST_CHECK_THROW(parse_reference_method("poisson"), std::invalid_argument);
  BOOST_CHECK_THROW(parse_surface_method("nope"), std::invalid_argument);
  BOOST_CHECK_THROW(parse_mesher("nope"), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(bunny_degree_1_resolution_128_beats_cgal_poisson) {
  const std::filesystem::path scan =
      std::filesystem::path(VC3D_SHARED_DATA_DIR) / "bunny/stanford_reconstruction/bun_zipper.ply";
  if (!std::filesystem::exists(scan)) return;  // the course data is optional
  const PointCloud cloud = read_ply_points(std::filesystem::path(VC3D_DATA_DIR) / "bunny/bunny_3dvc_hw2_normals.ply");
  const TriangleMesh ref = read_ply_mesh(scan);
  ReconstructOptions o;
  const Reconstruction mls = reconstruct(cloud, o);
  o.method = SurfaceMethod::cgal_poisson;
  const Reconstruction poisson = reconstruct(cloud, o);
  MeshQualityOptions q;
  q.samples = 30000;
  const MeshQuality qm = mesh_quality(mls.mesh, ref, q), qp = mesh_quality(poisson.mesh, ref, q);
  BOOST_TEST(mls.total_seconds < 10.0 * vc3d::testing::kTimeBoundScale);
  BOOST_TEST(qm.chamfer < qp.chamfer);
  BOOST_TEST(qm.fscore >= qp.fscore - 0.005);
  // Untrimmed and with tiles meshed, the sign rule closes the scan's holes.
  o.method = SurfaceMethod::mls;
  o.trim_factor = 0;
  o.marching_cubes.mesh_tiles = true;
  BOOST_TEST(count_boundary_edges(reconstruct(cloud, o).mesh) == 0);
}

BOOST_AUTO_TEST_SUITE_END()
