// Marching cubes on a sparse field, brick by brick, with every vertex keyed by the grid edge it
// lies on. Written here rather than through VTK's vtkFlyingEdges3D (used before): that filter
// needs a dense image of the whole box (4 GB of floats at resolution 1024) and returns vertices
// without the edge they came from, so bricks could only be welded by comparing positions.
//
// The surface inside a cube is built from its faces: on each face the crossings of the iso level
// are joined by segments that keep the positive region on their right (seen from outside the
// cube), a face with four crossings is split by the asymptotic decider of its bilinear
// interpolant (Nielson and Hamann 1991), and the segments of the six faces chain into closed
// loops, fan-triangulated. Each face's segments depend only on its four values, so the two cubes
// that share a face agree on it and the surface is closed wherever the field is.
#include "vc3d/geometry/marching_cubes.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unordered_map>

namespace vc3d::geometry {
namespace {

// Corner c of a cube sits at (c & 1, (c >> 1) & 1, (c >> 2) & 1). Faces list their corners
// counter-clockwise seen from outside the cube.
constexpr int kFaces[6][4] = {
    {0, 4, 6, 2}, {1, 3, 7, 5},  // -x, +x
    {0, 1, 5, 4}, {2, 6, 7, 3},  // -y, +y
    {0, 2, 3, 1}, {4, 5, 7, 6},  // -z, +z
};

// Local id of the cube edge between corners a and b (they differ in one bit): 4 * axis + the two
// other bits of the lower corner.
int edge_id(int a, int b) {
  const int diff = a ^ b;
  const int axis = diff == 1 ? 0 : diff == 2 ? 1 : 2;
  const int lower = std::min(a, b);
  int rest = 0, bit = 0;
  for (int t = 0; t < 3; ++t) {
    if (t == axis) continue;
    rest |= ((lower >> t) & 1) << bit++;
  }
  return 4 * axis + rest;
}

struct EdgeInfo {
  int lower = 0;  // lower corner
  int axis = 0;
};

std::array<EdgeInfo, 12> make_edges() {
  std::array<EdgeInfo, 12> e{};
  for (int c = 0; c < 8; ++c)
    for (int axis = 0; axis < 3; ++axis)
      if (!((c >> axis) & 1)) e[edge_id(c, c | (1 << axis))] = {c, axis};
  return e;
}

const std::array<EdgeInfo, 12> kEdges = make_edges();

// Loops of one cube as sequences of local edge ids; returns the number of loops written.
// `positive[c]`: corner value >= iso. `f`: corner values minus iso.
int cube_loops(const double f[8], const bool positive[8], int loops[6][13], int lengths[6]) {
  int next[12];
  std::fill(next, next + 12, -1);
  for (const auto& face : kFaces) {
    int crossings[4], kinds[4], m = 0;  // kind 1: negative to positive going round (an "A")
    for (int t = 0; t < 4; ++t) {
      const int a = face[t], b = face[(t + 1) % 4];
      if (positive[a] == positive[b]) continue;
      crossings[m] = edge_id(a, b);
      kinds[m] = positive[b] ? 1 : 0;
      ++m;
    }
    if (m == 2) {
      const int from = kinds[0] ? 0 : 1;
      next[crossings[from]] = crossings[1 - from];
    } else if (m == 4) {
      // Saddle of the bilinear interpolant on the face; positive saddle joins the positive corners.
      const double f0 = f[face[0]], f1 = f[face[1]], f2 = f[face[2]], f3 = f[face[3]];
      const double den = f0 + f2 - f1 - f3;
      const double saddle = den != 0 ? (f0 * f2 - f1 * f3) / den : 0.0;
      const bool join_positive = saddle >= 0;
      // Each A crossing starts a segment: to the following B (cuts off a positive corner) or to
      // the preceding B (cuts off a negative corner, joining the positive ones).
      for (int t = 0; t < 4; ++t) {
        if (!kinds[t]) continue;
        const int to = join_positive ? (t + 3) % 4 : (t + 1) % 4;
        next[crossings[t]] = crossings[to];
      }
    }
  }
  int count = 0;
  bool used[12] = {};
  for (int start = 0; start < 12; ++start) {
    if (next[start] < 0 || used[start]) continue;
    int length = 0;
    for (int e = start; !used[e]; e = next[e]) {
      used[e] = true;
      loops[count][length++] = e;
    }
    lengths[count++] = length;
  }
  return count;
}

}  // namespace

GridMesh marching_cubes_keyed(const SparseGrid& field, const MarchingCubesOptions& options) {
  const Grid3& g = field.grid;
  if (g.cells.minCoeff() < 1 || !(g.voxel_size > 0))
    throw std::invalid_argument("marching_cubes: field.grid has no cells; expected >= 1 per axis");
  if (!std::isfinite(options.iso_value))
    throw std::invalid_argument("marching_cubes: options.iso_value is not finite");
  const Eigen::Vector3i held = field.held();
  const Eigen::Vector3i nv = g.vertices();
  const std::int64_t sx = nv.x(), sxy = std::int64_t(nv.x()) * nv.y();
  const int B = field.block_size;
  const std::int64_t per_block = std::int64_t(B) * B * B;
  const bool everywhere = options.mesh_tiles;

  GridMesh out;
  std::vector<double> vertices;
  std::vector<std::int32_t> faces;
  std::unordered_map<std::uint64_t, std::int32_t> index_of;
  auto vertex_of = [&](int i, int j, int k, int axis, double f0, double f1) {
    const std::uint64_t key = std::uint64_t((k * sxy + j * sx + i) * 3 + axis);
    const auto [it, inserted] = index_of.try_emplace(key, std::int32_t(out.keys.size()));
    if (inserted) {
      // From the edge's lower vertex, so every cube (and brick) computes the same position.
      const double t = f0 / (f0 - f1);
      Eigen::Vector3d p = g.position(i, j, k);
      p[axis] += t * g.voxel_size;
      vertices.insert(vertices.end(), {p.x(), p.y(), p.z()});
      out.keys.push_back(key);
    }
    return it->second;
  };

  // Cells with every corner held and, unless mesh_tiles, in an active block and with at least
  // one corner supported by data: tiles and unsupported vertices hold a sign-only outside value,
  // and a crossing between such values is a wall along the band or a plate through an isolated
  // outlier, not a surface the data put there.
  const std::int64_t nblocks = std::int64_t(field.blocks.x()) * field.blocks.y() * field.blocks.z();
  for (std::int64_t b = 0; b < nblocks; ++b) {
    const bool tile = field.block_slot[std::size_t(b)] < 0;
    if (tile && !everywhere) continue;
    const int bx = int(b % field.blocks.x()), by = int((b / field.blocks.x()) % field.blocks.y()),
              bz = int(b / (std::int64_t(field.blocks.x()) * field.blocks.y()));
    for (int local = 0; local < per_block; ++local) {
      const int li = bx * B + local % B, lj = by * B + (local / B) % B, lk = bz * B + local / (B * B);
      if (li + 1 >= held.x() || lj + 1 >= held.y() || lk + 1 >= held.z()) continue;
      const int i = field.first.x() + li, j = field.first.y() + lj, k = field.first.z() + lk;
      double f[8];
      bool positive[8];
      bool usable = true;
      int positives = 0, supported = 0;
      for (int c = 0; c < 8 && usable; ++c) {
        const int ci = i + (c & 1), cj = j + ((c >> 1) & 1), ck = k + ((c >> 2) & 1);
        if (!everywhere && field.slot_of(ci, cj, ck) < 0) usable = false;
        supported += field.is_supported(ci, cj, ck);
        f[c] = field.at(ci, cj, ck) - options.iso_value;
        if (std::isnan(f[c])) usable = false;  // a value nobody computed (see evaluate_box)
        positive[c] = f[c] >= 0;
        positives += positive[c];
      }
      if (!everywhere && supported == 0) usable = false;
      if (!usable || positives == 0 || positives == 8) continue;
      int loops[6][13], lengths[6];
      const int n = cube_loops(f, positive, loops, lengths);
      for (int l = 0; l < n; ++l) {
        std::int32_t ids[12];
        for (int t = 0; t < lengths[l]; ++t) {
          const EdgeInfo& e = kEdges[loops[l][t]];
          const int lower = e.lower, upper = e.lower | (1 << e.axis);
          ids[t] = vertex_of(i + (lower & 1), j + ((lower >> 1) & 1), k + ((lower >> 2) & 1), e.axis,
                             f[lower], f[upper]);
        }
        // The loops keep the positive side on their right: reverse them so that the right-hand
        // normal points towards increasing f.
        for (int t = 1; t + 1 < lengths[l]; ++t) faces.insert(faces.end(), {ids[0], ids[t + 1], ids[t]});
      }
    }
  }
  out.mesh.vertices = Eigen::Map<const Points>(vertices.data(), Eigen::Index(vertices.size() / 3), 3);
  out.mesh.faces = Eigen::Map<const Faces>(faces.data(), Eigen::Index(faces.size() / 3), 3);
  return out;
}

TriangleMesh weld(const std::vector<GridMesh>& parts) {
  std::unordered_map<std::uint64_t, std::int32_t> index_of;
  std::vector<double> vertices;
  std::vector<std::int32_t> faces;
  for (const GridMesh& part : parts) {
    if (std::int64_t(part.keys.size()) != part.mesh.vertices.rows())
      throw std::invalid_argument("weld: a part has " + std::to_string(part.keys.size()) + " keys for " +
                                  std::to_string(part.mesh.vertices.rows()) + " vertices; expected one each");
    for (Eigen::Index t = 0; t < part.mesh.faces.rows(); ++t) {
      for (int c = 0; c < 3; ++c) {
        const std::int32_t v = part.mesh.faces(t, c);
        if (v < 0 || v >= part.mesh.vertices.rows())
          throw std::invalid_argument("weld: face index " + std::to_string(v) + " is out of range");
        const auto [it, inserted] = index_of.try_emplace(part.keys[std::size_t(v)], std::int32_t(vertices.size() / 3));
        if (inserted) vertices.insert(vertices.end(), {part.mesh.vertices(v, 0), part.mesh.vertices(v, 1), part.mesh.vertices(v, 2)});
        faces.push_back(it->second);
      }
    }
  }
  TriangleMesh mesh;
  mesh.vertices = Eigen::Map<const Points>(vertices.data(), Eigen::Index(vertices.size() / 3), 3);
  mesh.faces = Eigen::Map<const Faces>(faces.data(), Eigen::Index(faces.size() / 3), 3);
  return mesh;
}

TriangleMesh marching_cubes(const SparseGrid& field, const MarchingCubesOptions& options) {
  return weld({marching_cubes_keyed(field, options)});
}

double mesh_area(const TriangleMesh& mesh) {
  double area = 0;
  for (Eigen::Index t = 0; t < mesh.faces.rows(); ++t) {
    const Eigen::Vector3d a = mesh.vertices.row(mesh.faces(t, 0)).transpose();
    const Eigen::Vector3d b = mesh.vertices.row(mesh.faces(t, 1)).transpose();
    const Eigen::Vector3d c = mesh.vertices.row(mesh.faces(t, 2)).transpose();
    area += 0.5 * (b - a).cross(c - a).norm();
  }
  return area;
}

double mesh_signed_volume(const TriangleMesh& mesh) {
  double v = 0;
  for (Eigen::Index t = 0; t < mesh.faces.rows(); ++t) {
    const Eigen::Vector3d a = mesh.vertices.row(mesh.faces(t, 0)).transpose();
    const Eigen::Vector3d b = mesh.vertices.row(mesh.faces(t, 1)).transpose();
    const Eigen::Vector3d c = mesh.vertices.row(mesh.faces(t, 2)).transpose();
    v += a.dot(b.cross(c)) / 6.0;
  }
  return v;
}

std::int64_t count_boundary_edges(const TriangleMesh& mesh) {
  std::unordered_map<std::uint64_t, int> uses;
  uses.reserve(std::size_t(mesh.faces.rows()) * 3);
  for (Eigen::Index t = 0; t < mesh.faces.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      std::uint64_t a = std::uint32_t(mesh.faces(t, k)), b = std::uint32_t(mesh.faces(t, (k + 1) % 3));
      if (a > b) std::swap(a, b);
      ++uses[(a << 32) | b];
    }
  }
  std::int64_t bad = 0;
  for (const auto& [edge, count] : uses) bad += count != 2 ? 1 : 0;
  return bad;
}

}  // namespace vc3d::geometry
