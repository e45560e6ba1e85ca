// vc3d::geometry for Python: NumPy arrays (or anything NumPy converts, torch tensors included)
// in, NumPy arrays out. No libtorch here: this translation unit compiles in seconds.
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl/filesystem.h>

#include "bindings.h"
#include "vc3d/geometry/normals.h"
#include "vc3d/geometry/ply_io.h"
#include "vc3d/geometry/point_io.h"
#include "vc3d/geometry/reconstruct.h"

namespace py = pybind11;
namespace g = vc3d::geometry;

namespace {

std::string shape_string(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

// An (N, 3) array-like as Points (a copy, float64); ValueError naming `name` otherwise. Finiteness
// is checked by the library (g::validate).
g::Points to_points(const py::handle& obj, const char* name) {
  auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
  if (!a) throw py::value_error(std::string(name) + ": expected an (N, 3) array of numbers, got " +
                                std::string(py::str(py::type::handle_of(obj).attr("__name__"))));
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw py::value_error(std::string(name) + ": expected shape (N, 3), got " + shape_string(a));
  g::Points p(a.shape(0), 3);
  if (p.size() > 0) std::memcpy(p.data(), a.data(), sizeof(double) * p.size());
  return p;
}

// An (F, 3) array-like of vertex indices as Faces; ValueError naming `name` otherwise.
g::Faces to_faces(const py::handle& obj, const char* name) {
  auto a = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(obj);
  if (!a) throw py::value_error(std::string(name) + ": expected an (F, 3) array of integers");
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw py::value_error(std::string(name) + ": expected shape (F, 3), got " + shape_string(a));
  g::Faces f(a.shape(0), 3);
  const std::int64_t* src = a.data();
  for (Eigen::Index i = 0; i < f.size(); ++i) {
    if (src[i] < 0 || src[i] > INT32_MAX)
      throw py::value_error(std::string(name) + ": index " + std::to_string(src[i]) + " out of range");
    f.data()[i] = static_cast<std::int32_t>(src[i]);
  }
  return f;
}

// Row-major (R, 3) Eigen matrix -> a new (R, 3) NumPy array.
template <typename Matrix>
py::array_t<typename Matrix::Scalar> to_numpy(const Matrix& m) {
  py::array_t<typename Matrix::Scalar> a({static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(3)});
  if (m.size() > 0) std::memcpy(a.mutable_data(), m.data(), sizeof(typename Matrix::Scalar) * m.size());
  return a;
}

g::PointCloud to_cloud(const py::object& points, const py::object& normals, const py::object& colors) {
  g::PointCloud cloud;
  cloud.points = to_points(points, "points");
  if (!normals.is_none()) cloud.normals = to_points(normals, "normals");
  if (!colors.is_none()) cloud.colours = to_points(colors, "colors");
  g::validate(cloud, "points");  // sizes agree, values finite; std::invalid_argument -> ValueError
  return cloud;
}

}  // namespace

namespace vc3d::python {

void bind_geometry(py::module_& m) {
  m.def(
      "reconstruct",
      [](const py::object& points, const py::object& normals, int degree, int resolution,
         const std::string& method, const std::string& basis) {
        const g::PointCloud cloud = to_cloud(points, normals, py::none());
        g::ReconstructOptions options;
        options.method = g::parse_surface_method(method);
        options.mls.degree = degree;
        options.mls.basis = g::parse_mls_basis(basis);
        options.resolution = resolution;
        g::Reconstruction r;
        {
          py::gil_scoped_release release;
          r = g::reconstruct(cloud, options);
        }
        return py::make_tuple(to_numpy(r.mesh.vertices), to_numpy(r.mesh.faces));
      },
      py::arg("points"), py::arg("normals") = py::none(), py::arg("degree") = 1, py::arg("resolution") = 128,
      py::arg("method") = "mls", py::arg("basis") = "sphere",
      R"(Reconstructs a triangle mesh from a point cloud; returns (vertices (V, 3) float64, faces (F, 3) int32).

points: (N, 3); normals: (N, 3) outward normals, or None to estimate and orient them.
degree: MLS polynomial degree 0, 1 or 2; resolution: voxels along the grid's longest side;
method: 'mls', 'cgal-poisson', 'pcl-poisson', 'pcl-greedy' or 'pcl-mls-greedy'; basis (degree 1):
'sphere' (the plane plus |x|^2, an algebraic sphere) or 'polynomial' (the plane). The other
options are vc3d::geometry::ReconstructOptions' defaults, as in `vc3d-reconstruct`.
Raises ValueError for bad input or options, RuntimeError when a stage fails.)");

  m.def(
      "estimate_normals",
      [](const py::object& points, int k, int orientation_k) {
        const g::Points p = to_points(points, "points");
        g::NormalEstimationOptions options;
        options.k = k;
        options.orientation_k = orientation_k;
        g::Points n;
        {
          py::gil_scoped_release release;
          n = g::estimate_normals(p, options);
        }
        return to_numpy(n);
      },
      py::arg("points"), py::kw_only(), py::arg("k") = 16, py::arg("orientation_k") = 12,
      R"(Unit normals (N, 3) of points (N, 3): PCA of the k nearest neighbours, oriented along a
minimum spanning tree (Hoppe et al. 1992) so a closed object's normals point outwards.
Raises ValueError for fewer than 3 points, non-finite points or k out of [3, 200].)");

  const auto cloud_dict = [](const g::PointCloud& c) {
    py::dict d;
    d["points"] = to_numpy(c.points);
    if (c.has_normals()) d["normals"] = to_numpy(c.normals);
    if (c.has_colours()) d["colors"] = to_numpy(c.colours);
    if (c.has_quality()) d["quality"] = py::array_t<double>(c.quality.size(), c.quality.data());
    return d;
  };
  m.def(
      "read_points",
      [cloud_dict](const std::filesystem::path& path) {
        g::PointCloud c;
        std::vector<std::string> notes;
        {
          py::gil_scoped_release release;
          c = g::read_points(path, {}, &notes);
        }
        py::dict d = cloud_dict(c);
        if (!notes.empty()) {
          py::list lines;
          for (const std::string& n : notes) lines.append(n);
          d["notes"] = lines;
        }
        return d;
      },
      py::arg("path"),
      R"(Reads the points of a .ply, .pcd, .xyz, .pwn, .pts, .off or .obj file (by extension): a
dict as read_ply returns, plus 'notes' (a list of sentences) when the reader decided something
from the file: columns told apart by their values, points or normals left out (a NaN or zero
normal is a missing one, docs/geometry.md), header lines skipped. PCD points whose x, y and z are
all NaN (invalid points of an organised scan) are left out. Raises RuntimeError for a file that
cannot be read or is truncated, ValueError for non-finite positions or an unknown extension.)");

  m.def(
      "read_mesh",
      [](const std::filesystem::path& path) {
        g::TriangleMesh mesh;
        {
          py::gil_scoped_release release;
          mesh = g::read_mesh(path);
        }
        return py::make_tuple(to_numpy(mesh.vertices), to_numpy(mesh.faces));
      },
      py::arg("path"),
      "Reads a triangle mesh from .ply, .off or .obj: (vertices (V, 3) float64, faces (F, 3) int32).");

  m.def(
      "read_ply",
      [cloud_dict](const std::filesystem::path& path) {
        g::PointCloud c;
        {
          py::gil_scoped_release release;
          c = g::read_ply_points(path);
        }
        return cloud_dict(c);
      },
      py::arg("path"),
      R"(Reads the vertices of a PLY file (ASCII or binary, float, double or integer properties).

Returns a dict: 'points' (N, 3) float64, and 'normals' (N, 3, unit length), 'colors' (N, 3 in
[0, 1]) and 'quality' (N,) when the file has them. Faces are ignored (read_ply_mesh reads them).
Raises RuntimeError when the file cannot be read or is not a valid PLY file, ValueError for
non-finite values or zero normals.)");

  m.def(
      "read_ply_mesh",
      [](const std::filesystem::path& path) {
        g::TriangleMesh mesh;
        {
          py::gil_scoped_release release;
          mesh = g::read_ply_mesh(path);
        }
        return py::make_tuple(to_numpy(mesh.vertices), to_numpy(mesh.faces));
      },
      py::arg("path"),
      "Reads a triangle mesh PLY: (vertices (V, 3) float64, faces (F, 3) int32); polygons are fan-triangulated.");

  m.def(
      "write_ply",
      [](const std::filesystem::path& path, const py::object& points, const py::object& normals,
         const py::object& colors, const py::object& faces, bool binary, bool float32) {
        g::PlyWriteOptions options;
        options.binary = binary;
        options.float32 = float32;
        if (!faces.is_none()) {
          if (!normals.is_none() || !colors.is_none())
            throw py::value_error("write_ply: normals and colors are written for point clouds only, not with faces");
          g::TriangleMesh mesh;
          mesh.vertices = to_points(points, "points");
          mesh.faces = to_faces(faces, "faces");
          py::gil_scoped_release release;
          g::write_ply_mesh(path, mesh, options);
          return;
        }
        const g::PointCloud cloud = to_cloud(points, normals, colors);
        py::gil_scoped_release release;
        g::write_ply_points(path, cloud, options);
      },
      py::arg("path"), py::arg("points"), py::arg("normals") = py::none(), py::arg("colors") = py::none(),
      py::arg("faces") = py::none(), py::kw_only(), py::arg("binary") = true, py::arg("float32") = true,
      R"(Writes a PLY file atomically: a point cloud (points, optional normals and colors in [0, 1],
each (N, 3)) or, with faces (F, 3), a triangle mesh. Coordinates are stored as float32 (what
PCL, MeshLab and CloudCompare expect); float32=False stores double; binary=False writes ASCII. Raises ValueError for inconsistent arrays, RuntimeError on IO failure.)");
}

}  // namespace vc3d::python
