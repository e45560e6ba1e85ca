#include "cluster_vertices.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <unordered_set>

namespace vc3d::report {

namespace {

// One clustering pass with `cells` cells along the longest side of the bounding box.
geometry::TriangleMesh cluster_once(const geometry::TriangleMesh& mesh, double cells) {
  const Eigen::RowVector3d lo = mesh.vertices.colwise().minCoeff(), hi = mesh.vertices.colwise().maxCoeff();
  const double cell = std::max((hi - lo).maxCoeff(), 1e-300) / cells;
  std::unordered_map<std::int64_t, std::int32_t> cluster_of_key;
  std::vector<std::int32_t> cluster(mesh.vertices.rows());
  std::vector<Eigen::RowVector3d> sums;
  std::vector<int> counts;
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v) {
    const Eigen::RowVector3d q = ((mesh.vertices.row(v) - lo) / cell).array().floor();
    const std::int64_t key = (static_cast<std::int64_t>(q.x()) * 2097152 + static_cast<std::int64_t>(q.y())) * 2097152 +
                             static_cast<std::int64_t>(q.z());
    const auto [it, added] = cluster_of_key.emplace(key, static_cast<std::int32_t>(sums.size()));
    if (added) {
      sums.push_back(Eigen::RowVector3d::Zero());
      counts.push_back(0);
    }
    cluster[v] = it->second;
    sums[it->second] += mesh.vertices.row(v);
    ++counts[it->second];
  }
  geometry::TriangleMesh out;
  out.vertices.resize(static_cast<Eigen::Index>(sums.size()), 3);
  for (std::size_t c = 0; c < sums.size(); ++c) out.vertices.row(c) = sums[c] / counts[c];
  std::vector<std::int32_t> kept;
  std::unordered_set<std::uint64_t> seen;
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    std::int32_t a = cluster[mesh.faces(f, 0)], b = cluster[mesh.faces(f, 1)], c = cluster[mesh.faces(f, 2)];
    if (a == b || b == c || a == c) continue;
    std::int32_t s[3] = {a, b, c};
    std::sort(s, s + 3);
    const std::uint64_t key = (static_cast<std::uint64_t>(s[0]) * 2097152u + s[1]) * 2097152u + s[2];
    if (!seen.insert(key).second) continue;
    kept.insert(kept.end(), {a, b, c});
  }
  out.faces.resize(static_cast<Eigen::Index>(kept.size() / 3), 3);
  std::copy(kept.begin(), kept.end(), out.faces.data());
  return out;
}

}  // namespace

geometry::TriangleMesh cluster_vertices(const geometry::TriangleMesh& mesh, std::int64_t max_faces) {
  if (max_faces < 1) throw std::invalid_argument("cluster_vertices: max_faces is " + std::to_string(max_faces) + "; expected >= 1");
  if (mesh.faces.rows() <= max_faces || mesh.vertices.rows() == 0) return mesh;
  // A surface on a grid of n cells per side has about c n^2 triangles: start from n = sqrt(max/2)
  // and rescale n by sqrt(target / got), keeping the largest result within the limit.
  double cells = std::max(2.0, std::sqrt(max_faces / 2.0));
  geometry::TriangleMesh best;
  bool have = false;
  for (int trial = 0; trial < 6; ++trial) {
    geometry::TriangleMesh m = cluster_once(mesh, cells);
    const double got = static_cast<double>(std::max<Eigen::Index>(m.faces.rows(), 1));
    if (m.faces.rows() <= max_faces && (!have || m.faces.rows() > best.faces.rows())) {
      best = std::move(m);
      have = true;
      if (got >= 0.85 * max_faces) break;
    }
    cells = std::max(1.0, cells * std::sqrt(0.95 * max_faces / got));
  }
  if (!have) best = cluster_once(mesh, 2.0);
  return best;
}

}  // namespace vc3d::report
