#pragma once
// A closed test mesh shared by the report's tests.

#include <cmath>
#include <vector>

#include "vc3d/geometry/types.h"

namespace vc3d::report::testing {

/// An n x n UV sphere of radius 1 around the origin: 2 + (n - 1) n vertices, 2 n (n - 1) triangles.
inline geometry::TriangleMesh uv_sphere(int n) {
  geometry::TriangleMesh m;
  m.vertices.resize(2 + (n - 1) * n, 3);
  m.vertices.row(0) << 0, 0, 1;
  m.vertices.row(1) << 0, 0, -1;
  for (int r = 1; r < n; ++r) {
    for (int s = 0; s < n; ++s) {
      const double t = M_PI * r / n, p = 2 * M_PI * s / n;
      m.vertices.row(2 + (r - 1) * n + s) << std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t);
    }
  }
  std::vector<int> f;
  auto at = [&](int r, int s) { return 2 + (r - 1) * n + (s % n); };
  for (int s = 0; s < n; ++s) {
    f.insert(f.end(), {0, at(1, s), at(1, s + 1)});
    f.insert(f.end(), {1, at(n - 1, s + 1), at(n - 1, s)});
    for (int r = 1; r + 1 < n; ++r) {
      f.insert(f.end(), {at(r, s), at(r + 1, s), at(r + 1, s + 1)});
      f.insert(f.end(), {at(r, s), at(r + 1, s + 1), at(r, s + 1)});
    }
  }
  m.faces.resize(static_cast<Eigen::Index>(f.size() / 3), 3);
  for (std::size_t i = 0; i < f.size(); ++i) m.faces.data()[i] = f[i];
  return m;
}

}  // namespace vc3d::report::testing
