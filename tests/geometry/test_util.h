#pragma once
// Helpers shared by the geometry tests: seeded sampling of analytic shapes and temp folders.
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "vc3d/geometry/types.h"

namespace vc3d::geometry::test {

/// A fresh, empty folder under the system temp folder, named after `tag`.
inline std::filesystem::path temp_dir(const std::string& tag) {
  static int counter = 0;
  const auto dir = std::filesystem::temp_directory_path() /
                   ("vc3d_geometry_" + tag + "_" + std::to_string(::getpid()) + "_" +
                    std::to_string(counter++));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

/// n points uniformly on a sphere (centre c, radius r) with outward unit normals; seeded.
inline PointCloud sample_sphere(int n, double r, const Eigen::Vector3d& c, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  PointCloud cloud;
  cloud.points.resize(n, 3);
  cloud.normals.resize(n, 3);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d d(g(rng), g(rng), g(rng));
    d.normalize();
    cloud.normals.row(i) = d.transpose();
    cloud.points.row(i) = (c + r * d).transpose();
  }
  return cloud;
}

/// n points area-uniformly on the torus about the z axis (centre circle radius R, tube radius
/// r < R) with outward unit normals; seeded (rejection on the tube angle).
inline PointCloud sample_torus(int n, double R, double r, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  PointCloud cloud;
  cloud.points.resize(n, 3);
  cloud.normals.resize(n, 3);
  const double two_pi = 2.0 * std::acos(-1.0);
  for (int i = 0; i < n;) {
    const double a = two_pi * u(rng), b = two_pi * u(rng);
    if (u(rng) * (R + r) > R + r * std::cos(b)) continue;  // area element (R + r cos b)
    const Eigen::Vector3d nrm(std::cos(b) * std::cos(a), std::cos(b) * std::sin(a), std::sin(b));
    cloud.normals.row(i) = nrm.transpose();
    cloud.points.row(i) = (Eigen::Vector3d(R * std::cos(a), R * std::sin(a), 0.0) + r * nrm).transpose();
    ++i;
  }
  return cloud;
}

/// n points on the surface of an axis-aligned box [lo, hi], area-uniform, outward normals.
inline PointCloud sample_box(int n, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                             unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Eigen::Vector3d s = hi - lo;
  const double areas[3] = {s.y() * s.z(), s.x() * s.z(), s.x() * s.y()};
  const double total = areas[0] + areas[1] + areas[2];
  PointCloud cloud;
  cloud.points.resize(n, 3);
  cloud.normals.resize(n, 3);
  for (int i = 0; i < n; ++i) {
    double pick = u(rng) * total;
    int axis = 0;
    while (axis < 2 && pick > areas[axis]) pick -= areas[axis++];
    const bool upper = u(rng) < 0.5;
    Eigen::Vector3d p(lo.x() + u(rng) * s.x(), lo.y() + u(rng) * s.y(), lo.z() + u(rng) * s.z());
    p[axis] = upper ? hi[axis] : lo[axis];
    Eigen::Vector3d nrm = Eigen::Vector3d::Zero();
    nrm[axis] = upper ? 1.0 : -1.0;
    cloud.points.row(i) = p.transpose();
    cloud.normals.row(i) = nrm.transpose();
  }
  return cloud;
}

/// Writes `bytes` to `path` as they are (a hand-written file of a test).
inline void write_file(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

/// Appends the bytes of `v` (little endian on the machines vc3d runs on) to `out`.
template <typename T>
void put(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

/// The message of what `f` throws (empty when it does not throw).
template <typename F>
std::string message_of(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

inline bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

}  // namespace vc3d::geometry::test
