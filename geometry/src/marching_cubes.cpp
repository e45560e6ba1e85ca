// Marching cubes through VTK's vtkFlyingEdges3D (a kept, fast, well-tested implementation that
// PCL already brings in). The sparse field is expanded into a float vtkImageData for the call.
#include "vc3d/geometry/marching_cubes.h"

#include <cmath>
#include <map>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include <Eigen/Geometry>

#include <vtkCellArray.h>
#include <vtkFloatArray.h>
#include <vtkFlyingEdges3D.h>
#include <vtkIdList.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>

namespace vc3d::geometry {

TriangleMesh marching_cubes(const SparseGrid& field, const MarchingCubesOptions& options) {
  const Grid3& g = field.grid;
  if (g.cells.minCoeff() < 1 || !(g.voxel_size > 0))
    throw std::invalid_argument("marching_cubes: field.grid has no cells; expected >= 1 per axis");
  if (!std::isfinite(options.iso_value))
    throw std::invalid_argument("marching_cubes: options.iso_value is not finite");
  const Eigen::Vector3i nv = g.vertices();
  vtkNew<vtkImageData> image;
  image->SetDimensions(nv.x(), nv.y(), nv.z());
  image->SetOrigin(g.origin.x(), g.origin.y(), g.origin.z());
  image->SetSpacing(g.voxel_size, g.voxel_size, g.voxel_size);
  vtkNew<vtkFloatArray> scalars;
  scalars->SetNumberOfComponents(1);
  scalars->SetNumberOfTuples(g.vertex_count());
  float* data = scalars->GetPointer(0);
#pragma omp parallel for schedule(static)
  for (int k = 0; k < nv.z(); ++k)
    for (int j = 0; j < nv.y(); ++j)
      for (int i = 0; i < nv.x(); ++i)
        data[(std::int64_t(k) * nv.y() + j) * nv.x() + i] =
            static_cast<float>(field.at(i, j, k) - options.iso_value);
  image->GetPointData()->SetScalars(scalars);

  vtkNew<vtkFlyingEdges3D> fe;
  fe->SetInputData(image);
  fe->SetValue(0, 0.0);
  fe->ComputeNormalsOff();
  fe->ComputeGradientsOff();
  fe->ComputeScalarsOff();
  fe->InterpolateAttributesOff();
  fe->Update();
  vtkPolyData* poly = fe->GetOutput();
  if (!poly) throw std::runtime_error("marching_cubes: vtkFlyingEdges3D produced no output");

  TriangleMesh mesh;
  const vtkIdType np = poly->GetNumberOfPoints();
  mesh.vertices.resize(np, 3);
  for (vtkIdType p = 0; p < np; ++p) {
    double x[3];
    poly->GetPoint(p, x);
    mesh.vertices.row(p) << x[0], x[1], x[2];
  }
  vtkCellArray* polys = poly->GetPolys();
  mesh.faces.resize(polys->GetNumberOfCells(), 3);
  vtkNew<vtkIdList> ids;
  Eigen::Index f = 0;
  for (polys->InitTraversal(); polys->GetNextCell(ids);) {
    if (ids->GetNumberOfIds() != 3) continue;
    for (int k = 0; k < 3; ++k) mesh.faces(f, k) = static_cast<std::int32_t>(ids->GetId(k));
    ++f;
  }
  mesh.faces.conservativeResize(f, 3);

  // Orientation: compare face normals with the field's gradient (central differences of the
  // trilinear field) and flip every face when most disagree.
  double agreement = 0;
  const double h = 0.5 * g.voxel_size;
  for (Eigen::Index t = 0; t < mesh.faces.rows(); t += std::max<Eigen::Index>(1, mesh.faces.rows() / 2000)) {
    const Eigen::Vector3d a = mesh.vertices.row(mesh.faces(t, 0)).transpose();
    const Eigen::Vector3d b = mesh.vertices.row(mesh.faces(t, 1)).transpose();
    const Eigen::Vector3d c = mesh.vertices.row(mesh.faces(t, 2)).transpose();
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const Eigen::Vector3d m = (a + b + c) / 3.0;
    Eigen::Vector3d grad;
    for (int d = 0; d < 3; ++d) {
      Eigen::Vector3d e = Eigen::Vector3d::Zero();
      e[d] = h;
      grad[d] = field.interpolate(m + e) - field.interpolate(m - e);
    }
    agreement += n.dot(grad) > 0 ? 1.0 : -1.0;
  }
  if (agreement < 0) mesh.faces.col(1).swap(mesh.faces.col(2));
  return mesh;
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
