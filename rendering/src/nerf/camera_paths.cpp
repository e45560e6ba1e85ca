#include "vc3d/rendering/nerf/camera_paths.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace vc3d::rendering::nerf {
namespace {

using Vec = std::array<double, 3>;
using Quat = std::array<double, 4>;  // (w, x, y, z)

Vec add(const Vec& a, const Vec& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec sub(const Vec& a, const Vec& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec mul(const Vec& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
double dot(const Vec& a, const Vec& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec cross(const Vec& a, const Vec& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double norm(const Vec& a) { return std::sqrt(dot(a, a)); }
Vec normalized(const Vec& a, const char* what) {
  const double n = norm(a);
  if (!(n > 1e-12)) throw std::invalid_argument(std::string(what) + ": a direction of zero length");
  return mul(a, 1.0 / n);
}

// Camera-to-world poses as V rows of 12 doubles (row-major 3x4), checked.
std::vector<std::array<double, 12>> read_poses(const torch::Tensor& c2w, const char* what) {
  if (!c2w.defined() || c2w.dim() != 3 || (c2w.size(1) != 3 && c2w.size(1) != 4) || c2w.size(2) != 4 ||
      !c2w.is_floating_point())
    throw std::invalid_argument(std::string(what) + ": camera_to_world must be floating (V, 4, 4) or (V, 3, 4), got " +
                                (c2w.defined() ? c10::str(c2w.sizes()) : std::string("undefined")));
  const auto m = c2w.narrow(1, 0, 3).to(torch::kDouble).contiguous();
  if (!torch::isfinite(m).all().item<bool>())
    throw std::invalid_argument(std::string(what) + ": camera_to_world holds non-finite values");
  std::vector<std::array<double, 12>> out(m.size(0));
  const double* p = m.data_ptr<double>();
  for (std::size_t v = 0; v < out.size(); ++v) std::copy(p + 12 * v, p + 12 * v + 12, out[v].begin());
  return out;
}

Vec column(const std::array<double, 12>& m, int c) { return {m[c], m[4 + c], m[8 + c]}; }

// (4, 4) pose of axes x, y, z (columns) and centre.
void put_pose(double* out, const Vec& x, const Vec& y, const Vec& z, const Vec& centre) {
  for (int r = 0; r < 3; ++r) {
    out[4 * r + 0] = x[r];
    out[4 * r + 1] = y[r];
    out[4 * r + 2] = z[r];
    out[4 * r + 3] = centre[r];
  }
  out[12] = out[13] = out[14] = 0;
  out[15] = 1;
}

// A pose at `eye` whose backward axis is `backward` and whose up is as close to `up` as it can
// be (NeRF's viewmatrix).
void put_view(double* out, const Vec& backward, const Vec& up, const Vec& eye, const char* what) {
  const Vec z = normalized(backward, what);
  const Vec x = normalized(cross(up, z), what);
  put_pose(out, x, cross(z, x), z, eye);
}

// Rotation (row-major 3x3 of the pose's first three columns) to a unit quaternion, w >= 0,
// re-orthonormalised first (poses read from files carry rounding).
Quat to_quaternion(const std::array<double, 12>& m) {
  const Vec x = normalized(column(m, 0), "camera path"), y0 = column(m, 1);
  const Vec z = normalized(cross(x, y0), "camera path");
  const Vec y = cross(z, x);
  const double r[3][3] = {{x[0], y[0], z[0]}, {x[1], y[1], z[1]}, {x[2], y[2], z[2]}};
  Quat q;
  const double tr = r[0][0] + r[1][1] + r[2][2];
  if (tr > 0) {
    const double s = 2 * std::sqrt(tr + 1);
    q = {0.25 * s, (r[2][1] - r[1][2]) / s, (r[0][2] - r[2][0]) / s, (r[1][0] - r[0][1]) / s};
  } else if (r[0][0] > r[1][1] && r[0][0] > r[2][2]) {
    const double s = 2 * std::sqrt(1 + r[0][0] - r[1][1] - r[2][2]);
    q = {(r[2][1] - r[1][2]) / s, 0.25 * s, (r[0][1] + r[1][0]) / s, (r[0][2] + r[2][0]) / s};
  } else if (r[1][1] > r[2][2]) {
    const double s = 2 * std::sqrt(1 + r[1][1] - r[0][0] - r[2][2]);
    q = {(r[0][2] - r[2][0]) / s, (r[0][1] + r[1][0]) / s, 0.25 * s, (r[1][2] + r[2][1]) / s};
  } else {
    const double s = 2 * std::sqrt(1 + r[2][2] - r[0][0] - r[1][1]);
    q = {(r[1][0] - r[0][1]) / s, (r[0][2] + r[2][0]) / s, (r[1][2] + r[2][1]) / s, 0.25 * s};
  }
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (double& c : q) c /= n;
  if (q[0] < 0)
    for (double& c : q) c = -c;
  return q;
}

Quat slerp(Quat a, const Quat& b, double s) {
  double c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  if (c < 0) {  // the shorter arc
    for (double& v : a) v = -v;
    c = -c;
  }
  Quat q;
  if (c > 1 - 1e-10) {
    for (int k = 0; k < 4; ++k) q[k] = a[k] + s * (b[k] - a[k]);
  } else {
    const double angle = std::acos(c), sa = std::sin(angle);
    const double wa = std::sin((1 - s) * angle) / sa, wb = std::sin(s * angle) / sa;
    for (int k = 0; k < 4; ++k) q[k] = wa * a[k] + wb * b[k];
  }
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (double& v : q) v /= n;
  return q;
}

void put_rotation(double* out, const Quat& q, const Vec& centre) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const Vec cx = {1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)};
  const Vec cy = {2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)};
  const Vec cz = {2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)};
  put_pose(out, cx, cy, cz, centre);
}

}  // namespace

std::string to_string(CameraPath path) {
  switch (path) {
    case CameraPath::orbit: return "orbit";
    case CameraPath::interpolate: return "interpolate";
    case CameraPath::spiral: return "spiral";
  }
  return "?";
}

CameraPath parse_camera_path(const std::string& name) {
  for (CameraPath p : {CameraPath::orbit, CameraPath::interpolate, CameraPath::spiral})
    if (name == to_string(p)) return p;
  throw std::invalid_argument("camera path '" + name + "' is unknown; expected orbit, interpolate or spiral");
}

std::array<double, 3> estimate_up(const torch::Tensor& camera_to_world) {
  const auto poses = read_poses(camera_to_world, "estimate_up");
  if (poses.empty()) throw std::invalid_argument("estimate_up: no cameras");
  Vec sum{0, 0, 0};
  for (const auto& p : poses) sum = add(sum, normalized(column(p, 1), "estimate_up"));
  if (norm(sum) < 1e-6 * double(poses.size()))
    throw std::invalid_argument("estimate_up: the cameras' up axes cancel out; no up direction");
  return normalized(sum, "estimate_up");
}

torch::Tensor interpolate_poses(const torch::Tensor& camera_to_world, int n_frames) {
  const auto poses = read_poses(camera_to_world, "interpolate_poses");
  const std::int64_t V = std::int64_t(poses.size());
  if (V < 2) throw std::invalid_argument("interpolate_poses: needs at least 2 cameras, got " + std::to_string(V));
  if (n_frames < 2) throw std::invalid_argument("interpolate_poses: n_frames must be >= 2");
  std::vector<Vec> c(V);
  std::vector<Quat> q(V);
  for (std::int64_t v = 0; v < V; ++v) {
    c[v] = column(poses[v], 3);
    q[v] = to_quaternion(poses[v]);
  }
  // Neighbours beyond the ends mirrored, so that the end segments bend as their neighbours.
  const auto at = [&](std::int64_t i) -> Vec {
    if (i < 0) return sub(mul(c[0], 2), c[1]);
    if (i >= V) return sub(mul(c[V - 1], 2), c[V - 2]);
    return c[i];
  };
  auto out = torch::empty({n_frames, 4, 4}, torch::kDouble);
  double* p = out.data_ptr<double>();
  for (int k = 0; k < n_frames; ++k) {
    const double u = double(k) * double(V - 1) / double(n_frames - 1);
    const std::int64_t i = std::min<std::int64_t>(V - 2, std::int64_t(std::floor(u)));
    const double s = u - double(i);
    // Uniform Catmull-Rom between c[i] and c[i + 1].
    const Vec p0 = at(i - 1), p1 = c[i], p2 = c[i + 1], p3 = at(i + 2);
    const double s2 = s * s, s3 = s2 * s;
    Vec centre;
    for (int a = 0; a < 3; ++a)
      centre[a] = 0.5 * (2 * p1[a] + (p2[a] - p0[a]) * s + (2 * p0[a] - 5 * p1[a] + 4 * p2[a] - p3[a]) * s2 +
                         (3 * p1[a] - p0[a] - 3 * p2[a] + p3[a]) * s3);
    put_rotation(p + 16 * k, slerp(q[i], q[i + 1], s), centre);
  }
  return out;
}

torch::Tensor spiral_poses(const torch::Tensor& camera_to_world, int n_frames, double near, double far,
                           double rotations, double focus) {
  const auto poses = read_poses(camera_to_world, "spiral_poses");
  if (poses.empty()) throw std::invalid_argument("spiral_poses: no cameras");
  if (n_frames < 1) throw std::invalid_argument("spiral_poses: n_frames must be >= 1");
  const double V = double(poses.size());
  Vec centre{0, 0, 0}, back{0, 0, 0}, up{0, 0, 0};
  for (const auto& p : poses) {
    centre = add(centre, mul(column(p, 3), 1.0 / V));
    back = add(back, column(p, 2));
    up = add(up, column(p, 1));
  }
  const Vec z = normalized(back, "spiral_poses"), x = normalized(cross(up, z), "spiral_poses");
  const Vec y = cross(z, x);
  // 90th percentile of |offset| along each axis of the mean pose.
  std::array<double, 3> radius{};
  for (int a = 0; a < 3; ++a) {
    const Vec axis = a == 0 ? x : a == 1 ? y : z;
    std::vector<double> off;
    for (const auto& p : poses) off.push_back(std::abs(dot(sub(column(p, 3), centre), axis)));
    std::sort(off.begin(), off.end());
    const double pos = 0.9 * double(off.size() - 1);
    const std::size_t lo = std::size_t(std::floor(pos));
    const std::size_t hi = std::min(off.size() - 1, lo + 1);
    radius[a] = off[lo] + (pos - double(lo)) * (off[hi] - off[lo]);
  }
  if (!(focus > 0)) {
    if (near > 0 && far > near) {
      focus = 1.0 / (0.25 / (0.9 * near) + 0.75 / (5.0 * far));
    } else {
      focus = dot(sub(Vec{0, 0, 0}, centre), mul(z, -1.0));  // along the viewing axis -z
      focus = std::max(focus, std::max({radius[0], radius[1], 1e-3}));
    }
  }
  const Vec target = sub(centre, mul(z, focus));
  auto out = torch::empty({n_frames, 4, 4}, torch::kDouble);
  double* p = out.data_ptr<double>();
  for (int k = 0; k < n_frames; ++k) {
    const double theta = 2 * M_PI * rotations * double(k) / double(n_frames);
    const Vec eye = add(centre, add(add(mul(x, radius[0] * std::cos(theta)), mul(y, -radius[1] * std::sin(theta))),
                                    mul(z, -radius[2] * std::sin(0.5 * theta))));
    put_view(p + 16 * k, sub(eye, target), y, eye, "spiral_poses");
  }
  return out;
}

torch::Tensor orbit_poses(const std::array<double, 3>& up_in, double radius, double height, int n_frames) {
  if (n_frames < 1) throw std::invalid_argument("orbit_poses: n_frames must be >= 1");
  if (!(radius > 0)) throw std::invalid_argument("orbit_poses: radius must be > 0");
  const Vec up = normalized(up_in, "orbit_poses");
  // Two axes completing up to a right-handed frame (e1, e2, up); for up = +Z, e1 = +X, e2 = +Y.
  const Vec helper = std::abs(up[0]) < 0.9 ? Vec{1, 0, 0} : Vec{0, 1, 0};
  const Vec e2 = normalized(cross(up, helper), "orbit_poses");
  const Vec e1 = cross(e2, up);
  auto out = torch::empty({n_frames, 4, 4}, torch::kDouble);
  double* p = out.data_ptr<double>();
  for (int k = 0; k < n_frames; ++k) {
    const double theta = 2 * M_PI * double(k) / double(n_frames) + M_PI / 2;
    const Vec eye = add(add(mul(e1, radius * std::cos(theta)), mul(e2, radius * std::sin(theta))), mul(up, height));
    put_view(p + 16 * k, eye, up, eye, "orbit_poses");
  }
  return out;
}

}  // namespace vc3d::rendering::nerf
