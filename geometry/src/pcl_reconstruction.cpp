// PCL's Poisson, greedy projection triangulation and MLS smoothing, one translation unit.
#include <array>
#include <cmath>
#include <cstdio>
#include <fcntl.h>
#include <unistd.h>
#include <stdexcept>
#include <string>

#include <pcl/PolygonMesh.h>
#include <pcl/conversions.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/gp3.h>
#include <pcl/surface/mls.h>
#include <pcl/surface/poisson.h>

#include "reference_common.h"
#include "vc3d/geometry/offset_constraints.h"

namespace vc3d::geometry::detail {
namespace {

using Cloud = pcl::PointCloud<pcl::PointNormal>;

// PCL's Poisson prints diagnostics ("Vertex pair not in list") with printf on stdout, which would
// corrupt a caller's stdout (benchmarks print JSON there): point fd 1 at /dev/null meanwhile.
class SilenceStdout {
 public:
  SilenceStdout() {
    std::fflush(stdout);
    saved_ = ::dup(1);
    const int null = ::open("/dev/null", O_WRONLY);
    if (saved_ >= 0 && null >= 0) ::dup2(null, 1);
    if (null >= 0) ::close(null);
  }
  ~SilenceStdout() {
    std::fflush(stdout);
    if (saved_ >= 0) {
      ::dup2(saved_, 1);
      ::close(saved_);
    }
  }
  SilenceStdout(const SilenceStdout&) = delete;
  SilenceStdout& operator=(const SilenceStdout&) = delete;

 private:
  int saved_ = -1;
};

Cloud::Ptr to_pcl(const PointCloud& cloud) {
  Cloud::Ptr out(new Cloud);
  out->resize(cloud.points.rows());
  for (Eigen::Index i = 0; i < cloud.points.rows(); ++i) {
    pcl::PointNormal& p = (*out)[i];
    p.x = float(cloud.points(i, 0));
    p.y = float(cloud.points(i, 1));
    p.z = float(cloud.points(i, 2));
    p.normal_x = float(cloud.normals(i, 0));
    p.normal_y = float(cloud.normals(i, 1));
    p.normal_z = float(cloud.normals(i, 2));
  }
  return out;
}

template <typename PointT>
TriangleMesh from_polygons(const pcl::PointCloud<PointT>& cloud, const std::vector<pcl::Vertices>& polygons) {
  TriangleMesh out;
  out.vertices.resize(cloud.size(), 3);
  for (std::size_t i = 0; i < cloud.size(); ++i) out.vertices.row(i) << cloud[i].x, cloud[i].y, cloud[i].z;
  std::vector<std::array<std::int32_t, 3>> faces;
  for (const auto& poly : polygons)
    for (std::size_t k = 2; k < poly.vertices.size(); ++k)
      faces.push_back({std::int32_t(poly.vertices[0]), std::int32_t(poly.vertices[k - 1]),
                       std::int32_t(poly.vertices[k])});
  out.faces.resize(faces.size(), 3);
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) out.faces(f, k) = faces[f][k];
  return out;
}

TriangleMesh greedy(const Cloud::Ptr& cloud, double spacing, const ReferenceOptions& o) {
  pcl::search::KdTree<pcl::PointNormal>::Ptr tree(new pcl::search::KdTree<pcl::PointNormal>);
  tree->setInputCloud(cloud);
  pcl::GreedyProjectionTriangulation<pcl::PointNormal> gp3;
  gp3.setSearchRadius(o.greedy_radius_factor * spacing);
  gp3.setMu(o.greedy_mu);
  gp3.setMaximumNearestNeighbors(o.greedy_max_neighbours);
  gp3.setMaximumSurfaceAngle(M_PI / 4);
  gp3.setMinimumAngle(M_PI / 18);
  gp3.setMaximumAngle(2 * M_PI / 3);
  gp3.setNormalConsistency(true);
  gp3.setInputCloud(cloud);
  gp3.setSearchMethod(tree);
  std::vector<pcl::Vertices> polygons;
  gp3.reconstruct(polygons);
  if (polygons.empty()) throw std::runtime_error("PCL greedy projection produced no triangles");
  return from_polygons(*cloud, polygons);
}

}  // namespace

TriangleMesh pcl_reference(const PointCloud& cloud, ReferenceMethod method, const ReferenceOptions& o) {
  const Cloud::Ptr pcl_cloud = to_pcl(cloud);
  const double spacing = mean_point_spacing(cloud.points);
  if (method == ReferenceMethod::pcl_greedy) return greedy(pcl_cloud, spacing, o);
  if (method == ReferenceMethod::pcl_mls_greedy) {
    pcl::search::KdTree<pcl::PointNormal>::Ptr tree(new pcl::search::KdTree<pcl::PointNormal>);
    pcl::MovingLeastSquares<pcl::PointNormal, pcl::PointNormal> mls;
    mls.setInputCloud(pcl_cloud);
    mls.setSearchMethod(tree);
    mls.setSearchRadius(o.mls_radius_factor * spacing);
    mls.setPolynomialOrder(o.mls_order);
    mls.setComputeNormals(true);
    Cloud::Ptr smoothed(new Cloud);
    mls.process(*smoothed);
    if (smoothed->empty()) throw std::runtime_error("PCL MLS smoothing produced no points");
    // PCL's MLS normals have an arbitrary sign: orient them like the nearest input normal.
    pcl::search::KdTree<pcl::PointNormal> input_tree;
    input_tree.setInputCloud(pcl_cloud);
    std::vector<int> idx(1);
    std::vector<float> d2(1);
    for (auto& p : *smoothed) {
      input_tree.nearestKSearch(p, 1, idx, d2);
      const auto& q = (*pcl_cloud)[idx[0]];
      if (p.normal_x * q.normal_x + p.normal_y * q.normal_y + p.normal_z * q.normal_z < 0) {
        p.normal_x = -p.normal_x;
        p.normal_y = -p.normal_y;
        p.normal_z = -p.normal_z;
      }
    }
    return greedy(smoothed, spacing, o);
  }
  // PCL Poisson.
  pcl::Poisson<pcl::PointNormal> poisson;
  poisson.setDepth(o.pcl_poisson_depth);
  poisson.setInputCloud(pcl_cloud);
  pcl::PolygonMesh mesh;
  {
    const SilenceStdout quiet;
    poisson.reconstruct(mesh);
  }
  if (mesh.polygons.empty())
    throw std::runtime_error("PCL Poisson (depth " + std::to_string(o.pcl_poisson_depth) +
                             ") produced no triangles");
  pcl::PointCloud<pcl::PointXYZ> vertices;  // PCL's Poisson writes positions only
  pcl::fromPCLPointCloud2(mesh.cloud, vertices);
  return from_polygons(vertices, mesh.polygons);
}

}  // namespace vc3d::geometry::detail
