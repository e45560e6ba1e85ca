#include "vc3d/geometry/vertex_normals.h"

namespace vc3d::geometry {

Points vertex_normals(const TriangleMesh& mesh) {
  validate(mesh, "vertex_normals: mesh");
  Points normals = Points::Zero(mesh.vertices.rows(), 3);
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const Eigen::Vector3d a = mesh.vertices.row(mesh.faces(f, 0)), b = mesh.vertices.row(mesh.faces(f, 1)),
                          c = mesh.vertices.row(mesh.faces(f, 2));
    const Eigen::RowVector3d n = (b - a).cross(c - a).transpose();  // twice the area, along the normal
    for (int k = 0; k < 3; ++k) normals.row(mesh.faces(f, k)) += n;
  }
  for (Eigen::Index v = 0; v < normals.rows(); ++v) {
    const double len = normals.row(v).norm();
    if (len > 0) normals.row(v) /= len;
  }
  return normals;
}

}  // namespace vc3d::geometry
