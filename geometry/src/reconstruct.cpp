#include "vc3d/geometry/reconstruct.h"

#include <chrono>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "kd_tree.h"

namespace vc3d::geometry {
namespace {

class Stopwatch {
 public:
  explicit Stopwatch(Reconstruction& r) : r_(r), start_(std::chrono::steady_clock::now()) {}
  void lap(const std::string& name) {
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - start_).count();
    r_.stages.push_back({name, s});
    r_.total_seconds += s;
    start_ = now;
  }

 private:
  Reconstruction& r_;
  std::chrono::steady_clock::time_point start_;
};

// Keeps the faces whose centroid lies within `max_distance` of an input point; drops the vertices
// no face uses any more.
TriangleMesh trim_far_faces(const TriangleMesh& mesh, const Points& points, double max_distance) {
  const detail::KdTree tree(points);
  std::vector<char> keep(mesh.faces.rows(), 0);
#pragma omp parallel for schedule(static)
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const Eigen::RowVector3d c = (mesh.vertices.row(mesh.faces(f, 0)) + mesh.vertices.row(mesh.faces(f, 1)) +
                                  mesh.vertices.row(mesh.faces(f, 2))) / 3.0;
    keep[f] = tree.nearest(c.data()).second <= max_distance * max_distance;
  }
  std::vector<std::int32_t> remap(mesh.vertices.rows(), -1);
  TriangleMesh out;
  std::vector<Eigen::Index> faces;
  std::int32_t next = 0;
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    if (!keep[f]) continue;
    faces.push_back(f);
    for (int k = 0; k < 3; ++k)
      if (remap[mesh.faces(f, k)] < 0) remap[mesh.faces(f, k)] = next++;
  }
  out.vertices.resize(next, 3);
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v)
    if (remap[v] >= 0) out.vertices.row(remap[v]) = mesh.vertices.row(v);
  out.faces.resize(Eigen::Index(faces.size()), 3);
  for (std::size_t t = 0; t < faces.size(); ++t)
    for (int k = 0; k < 3; ++k) out.faces(t, k) = remap[mesh.faces(faces[t], k)];
  return out;
}

}  // namespace

std::string to_string(SurfaceMethod method) {
  switch (method) {
    case SurfaceMethod::mls: return "mls";
    case SurfaceMethod::cgal_poisson: return "cgal-poisson";
    case SurfaceMethod::pcl_poisson: return "pcl-poisson";
    case SurfaceMethod::pcl_greedy: return "pcl-greedy";
    case SurfaceMethod::pcl_mls_greedy: return "pcl-mls-greedy";
  }
  return "unknown";
}

SurfaceMethod parse_surface_method(const std::string& name) {
  for (SurfaceMethod m : {SurfaceMethod::mls, SurfaceMethod::cgal_poisson, SurfaceMethod::pcl_poisson,
                          SurfaceMethod::pcl_greedy, SurfaceMethod::pcl_mls_greedy})
    if (to_string(m) == name) return m;
  throw std::invalid_argument("method '" + name +
                              "' is unknown; expected mls, cgal-poisson, pcl-poisson, pcl-greedy or pcl-mls-greedy");
}

std::string to_string(Mesher mesher) { return mesher == Mesher::cgal ? "cgal" : "marching-cubes"; }

Mesher parse_mesher(const std::string& name) {
  if (name == "marching-cubes") return Mesher::marching_cubes;
  if (name == "cgal") return Mesher::cgal;
  throw std::invalid_argument("mesher '" + name + "' is unknown; expected marching-cubes or cgal");
}

Reconstruction reconstruct(const PointCloud& input, const ReconstructOptions& options) {
  if (input.points.rows() < 3)
    throw std::invalid_argument("reconstruct: the cloud has " + std::to_string(input.points.rows()) +
                                " points; expected >= 3");
  validate(input, "reconstruct: cloud");
  if (!(options.trim_factor >= 0) || !std::isfinite(options.trim_factor))
    throw std::invalid_argument("reconstruct: options.trim_factor = " + std::to_string(options.trim_factor) +
                                "; expected >= 0");
  Reconstruction r;
  Stopwatch clock(r);
  const PointCloud* cloud = &input;
  PointCloud with_normals;
  if (!input.has_normals()) {
    with_normals.points = input.points;
    with_normals.colours = input.colours;
    with_normals.normals = estimate_normals(input.points, options.normals);
    cloud = &with_normals;
    r.normals_estimated = true;
    clock.lap("normals");
  }
  switch (options.method) {
    case SurfaceMethod::mls: {
      r.constraints = make_offset_constraints(*cloud, options.constraints);
      clock.lap("constraints");
      r.grid = make_grid(cloud->points, options.resolution, options.margin_fraction);
      const SparseGrid field = mls_implicit_grid(r.constraints, r.grid, options.mls, &r.mls_stats);
      clock.lap("mls");
      r.mesh = options.mesher == Mesher::cgal ? cgal_mesh_implicit(field, options.cgal_mesher)
                                              : marching_cubes(field, options.marching_cubes);
      clock.lap(options.mesher == Mesher::cgal ? "cgal-mesher" : "marching-cubes");
      if (options.trim_factor > 0) {
        r.mesh = trim_far_faces(r.mesh, cloud->points, options.trim_factor * mean_point_spacing(cloud->points));
        clock.lap("trim");
      }
      break;
    }
    case SurfaceMethod::cgal_poisson:
      r.mesh = reconstruct_reference(*cloud, ReferenceMethod::cgal_poisson, options.reference);
      clock.lap("cgal-poisson");
      break;
    case SurfaceMethod::pcl_poisson:
      r.mesh = reconstruct_reference(*cloud, ReferenceMethod::pcl_poisson, options.reference);
      clock.lap("pcl-poisson");
      break;
    case SurfaceMethod::pcl_greedy:
      r.mesh = reconstruct_reference(*cloud, ReferenceMethod::pcl_greedy, options.reference);
      clock.lap("pcl-greedy");
      break;
    case SurfaceMethod::pcl_mls_greedy:
      r.mesh = reconstruct_reference(*cloud, ReferenceMethod::pcl_mls_greedy, options.reference);
      clock.lap("pcl-mls-greedy");
      break;
  }
  return r;
}

}  // namespace vc3d::geometry
