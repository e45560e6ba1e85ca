#include "vc3d/rendering/camera.h"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "vc3d/common/check.h"

namespace vc3d::rendering {
namespace {

using Vec3 = std::array<double, 3>;

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double norm(const Vec3& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }
Vec3 scale(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }

std::string vec_str(const Vec3& v) {
  std::ostringstream s;
  s << "(" << v[0] << ", " << v[1] << ", " << v[2] << ")";
  return s.str();
}

void check_image_size(ImageSize size, const char* who) {
  common::require(size.width > 0 && size.height > 0, std::string(who) + ": image_size",
                  std::to_string(size.width) + "x" + std::to_string(size.height), "positive");
}

}  // namespace

torch::Tensor PerspectiveCamera::center() const {
  check_camera(*this);
  return -torch::matmul(T, R.transpose(0, 1));
}

PerspectiveCamera PerspectiveCamera::to(torch::Dtype dtype) const {
  PerspectiveCamera out = *this;
  out.R = R.to(dtype);
  out.T = T.to(dtype);
  return out;
}

void check_camera(const PerspectiveCamera& camera) {
  if (!camera.R.defined() || camera.R.dim() != 2 || camera.R.size(0) != 3 || camera.R.size(1) != 3)
    throw std::invalid_argument("camera.R must be a (3, 3) tensor");
  if (!camera.T.defined() || camera.T.dim() != 1 || camera.T.size(0) != 3)
    throw std::invalid_argument("camera.T must be a (3,) tensor");
  if (!camera.R.is_floating_point() || camera.R.scalar_type() != camera.T.scalar_type())
    throw std::invalid_argument("camera.R and camera.T must share one floating dtype");
  common::require(camera.focal_length[0] > 0 && camera.focal_length[1] > 0, "camera.focal_length",
                  vec_str({camera.focal_length[0], camera.focal_length[1], 0}), "positive (x, y)");
  check_image_size(camera.image_size, "camera");
}

PerspectiveCamera look_at(const Vec3& eye, const Vec3& at, const Vec3& up, double focal,
                          ImageSize image_size) {
  common::require(focal > 0, "look_at: focal", focal, "> 0");
  check_image_size(image_size, "look_at");
  const Vec3 forward = sub(at, eye);
  const double fn = norm(forward);
  if (!(fn > 1e-12))
    throw std::invalid_argument("look_at: eye " + vec_str(eye) + " coincides with at " +
                                vec_str(at));
  const Vec3 z = scale(forward, 1.0 / fn);
  Vec3 x = cross(up, z);
  const double xn = norm(x);
  if (!(xn > 1e-9 * std::max(1.0, norm(up))))
    throw std::invalid_argument("look_at: up " + vec_str(up) +
                                " is parallel to the viewing direction " + vec_str(z));
  x = scale(x, 1.0 / xn);
  const Vec3 y = cross(z, x);
  auto opts = torch::TensorOptions().dtype(torch::kDouble);
  // R has the view axes as columns: X_view = (X_world - eye) R.
  torch::Tensor R = torch::tensor({x[0], y[0], z[0], x[1], y[1], z[1], x[2], y[2], z[2]}, opts)
                        .view({3, 3});
  torch::Tensor e = torch::tensor({eye[0], eye[1], eye[2]}, opts);
  torch::Tensor T = -torch::matmul(e, R);
  PerspectiveCamera camera;
  camera.R = R.to(torch::kFloat);
  camera.T = T.to(torch::kFloat);
  camera.focal_length = {focal, focal};
  camera.principal_point = {0.0, 0.0};
  camera.image_size = image_size;
  return camera;
}

std::vector<PerspectiveCamera> orbit_cameras(const OrbitOptions& options) {
  common::require(options.n_views > 0, "OrbitOptions.n_views", options.n_views, "> 0");
  common::require(options.radius > 0, "OrbitOptions.radius", options.radius, "> 0");
  std::vector<PerspectiveCamera> cameras;
  cameras.reserve(options.n_views);
  const double two_pi = 2.0 * M_PI;
  for (int i = 0; i < options.n_views; ++i) {
    // theta = linspace(0, 2 pi, n + 1)[:-1]
    const double theta = two_pi * i / options.n_views;
    const double c = std::cos(theta + M_PI / 2), s = std::sin(theta + M_PI / 2);
    const double r = options.radius;
    if (options.z_up) {
      cameras.push_back(look_at({r * c, r * s, options.height}, {0, 0, 0}, {0, 0, 1},
                                options.focal, options.image_size));
    } else {
      cameras.push_back(
          look_at({r * c, 0.0, -r * s}, {0, 0, 0}, {0, 1, 0}, options.focal, options.image_size));
    }
  }
  return cameras;
}

PerspectiveCamera camera_from_blender(const torch::Tensor& c2w, double camera_angle_x,
                                      ImageSize image_size) {
  if (!c2w.defined() || c2w.dim() != 2 || (c2w.size(0) != 4 && c2w.size(0) != 3) ||
      c2w.size(1) != 4) {
    throw std::invalid_argument("camera_from_blender: c2w must be (4, 4) or (3, 4), got " +
                                (c2w.defined() ? c10::str(c2w.sizes()) : std::string("undefined")));
  }
  if (!c2w.is_floating_point())
    throw std::invalid_argument("camera_from_blender: c2w must have a floating dtype");
  common::require(camera_angle_x > 0 && camera_angle_x < M_PI,
                  "camera_from_blender: camera_angle_x", camera_angle_x, "in (0, pi)");
  check_image_size(image_size, "camera_from_blender");
  const torch::Tensor m = c2w.detach().to(torch::kCPU);
  const torch::Tensor rot = m.index({torch::indexing::Slice(0, 3), torch::indexing::Slice(0, 3)});
  const torch::Tensor t = m.index({torch::indexing::Slice(0, 3), 3});
  // Blender camera (x right, y up, looking down -z) -> PyTorch3D view (x left, y up, z forward):
  // X_view = diag(-1, 1, -1) R_c2w^T (X - t), i.e. row-vector R = R_c2w diag(-1, 1, -1).
  const torch::Tensor flip = torch::tensor({-1.0, 1.0, -1.0}, m.options());
  PerspectiveCamera camera;
  camera.R = (rot * flip.view({1, 3})).contiguous();
  camera.T = -torch::matmul(t, camera.R);
  const double fx = 1.0 / std::tan(0.5 * camera_angle_x);
  camera.focal_length = {fx, fx * double(image_size.width) / double(image_size.height)};
  camera.principal_point = {0.0, 0.0};
  camera.image_size = image_size;
  return camera;
}

torch::Tensor world_to_ndc(const torch::Tensor& points_world, const PerspectiveCamera& camera) {
  check_camera(camera);
  TORCH_CHECK(points_world.dim() >= 1 && points_world.size(-1) == 3,
              "world_to_ndc: points must be (..., 3), got ", points_world.sizes());
  const torch::Tensor R = camera.R.to(points_world.scalar_type());
  const torch::Tensor T = camera.T.to(points_world.scalar_type());
  const torch::Tensor view = torch::matmul(points_world, R) + T;
  const torch::Tensor z = view.select(-1, 2);
  const torch::Tensor x = camera.focal_length[0] * view.select(-1, 0) / z + camera.principal_point[0];
  const torch::Tensor y = camera.focal_length[1] * view.select(-1, 1) / z + camera.principal_point[1];
  return torch::stack({x, y, z}, -1);
}

torch::Tensor ndc_to_pixel(const torch::Tensor& xy_ndc, ImageSize image_size) {
  check_image_size(image_size, "ndc_to_pixel");
  TORCH_CHECK(xy_ndc.dim() >= 1 && xy_ndc.size(-1) == 2, "ndc_to_pixel: xy must be (..., 2), got ",
              xy_ndc.sizes());
  const torch::Tensor col = (1.0 - xy_ndc.select(-1, 0)) * 0.5 * double(image_size.width - 1);
  const torch::Tensor row = (1.0 - xy_ndc.select(-1, 1)) * 0.5 * double(image_size.height - 1);
  return torch::stack({col, row}, -1);
}

}  // namespace vc3d::rendering
