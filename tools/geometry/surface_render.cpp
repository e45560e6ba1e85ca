#include "surface_render.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "vc3d/rendering/camera.h"
#include "vc3d/rendering/image_io.h"
#include "vc3d/rendering/point_splat.h"

namespace vc3d::tools::surface {
namespace {

struct Camera {
  Eigen::Matrix3d R;  // rows: right, up, towards viewer
  Eigen::Vector3d centre;
  double scale;  // pixels per world unit
  int size;
  Eigen::Vector3d project(const Eigen::Vector3d& x) const {  // (px, py, depth towards viewer)
    const Eigen::Vector3d c = R * (x - centre);
    return {0.5 * size + scale * c.x(), 0.5 * size - scale * c.y(), c.z()};
  }
};

Camera camera(const View& v) {
  const double az = v.azimuth_deg * M_PI / 180, el = v.elevation_deg * M_PI / 180;
  const Eigen::Vector3d back(std::sin(az) * std::cos(el), std::sin(el), std::cos(az) * std::cos(el));
  const Eigen::Vector3d right = Eigen::Vector3d::UnitY().cross(back).normalized();
  const Eigen::Vector3d up = back.cross(right);
  Camera c;
  c.R.row(0) = right.transpose();
  c.R.row(1) = up.transpose();
  c.R.row(2) = back.transpose();
  c.centre = v.centre;
  c.size = v.size;
  c.scale = 0.46 * v.size / std::max(v.radius, 1e-12);
  return c;
}

}  // namespace

View frame(const geometry::Points& points, int size) {
  View v;
  v.size = size;
  if (points.rows() == 0) return v;
  const Eigen::Vector3d lo = points.colwise().minCoeff().transpose(), hi = points.colwise().maxCoeff().transpose();
  v.centre = 0.5 * (lo + hi);
  v.radius = std::max(0.5 * (hi - lo).norm(), 1e-9);
  return v;
}

Eigen::Vector3d diverging_colour(double t) {
  t = std::clamp(t, -1.0, 1.0);
  const Eigen::Vector3d grey(0.75, 0.75, 0.75), blue(0.1, 0.25, 0.9), red(0.9, 0.15, 0.1);
  return t < 0 ? Eigen::Vector3d(grey + (-t) * (blue - grey)) : Eigen::Vector3d(grey + t * (red - grey));
}

cv::Mat render_mesh(const geometry::TriangleMesh& mesh, const View& view) {
  const Camera cam = camera(view);
  cv::Mat image(view.size, view.size, CV_8UC3, cv::Scalar(255, 255, 255));
  std::vector<double> depth(std::size_t(view.size) * view.size, -std::numeric_limits<double>::infinity());
  const Eigen::Vector3d light = Eigen::Vector3d(0.3, 0.5, 1.0).normalized();
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    Eigen::Vector3d w[3], p[3];
    for (int k = 0; k < 3; ++k) {
      w[k] = mesh.vertices.row(mesh.faces(f, k)).transpose();
      p[k] = cam.project(w[k]);
    }
    Eigen::Vector3d n = cam.R * (w[1] - w[0]).cross(w[2] - w[0]);
    if (n.norm() == 0) continue;
    n.normalize();
    const double shade = 0.25 + 0.75 * std::abs(n.dot(light));  // two-sided
    const bool front = n.z() >= 0;
    const cv::Vec3b colour = front ? cv::Vec3b(uchar(205 * shade), uchar(215 * shade), uchar(235 * shade))
                                   : cv::Vec3b(uchar(120 * shade), uchar(160 * shade), uchar(240 * shade));
    const int x0 = std::max(0, int(std::floor(std::min({p[0].x(), p[1].x(), p[2].x()}))));
    const int x1 = std::min(view.size - 1, int(std::ceil(std::max({p[0].x(), p[1].x(), p[2].x()}))));
    const int y0 = std::max(0, int(std::floor(std::min({p[0].y(), p[1].y(), p[2].y()}))));
    const int y1 = std::min(view.size - 1, int(std::ceil(std::max({p[0].y(), p[1].y(), p[2].y()}))));
    const double area = (p[1].x() - p[0].x()) * (p[2].y() - p[0].y()) - (p[2].x() - p[0].x()) * (p[1].y() - p[0].y());
    if (std::abs(area) < 1e-12) continue;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        const double b0 = ((p[1].x() - px) * (p[2].y() - py) - (p[2].x() - px) * (p[1].y() - py)) / area;
        const double b1 = ((p[2].x() - px) * (p[0].y() - py) - (p[0].x() - px) * (p[2].y() - py)) / area;
        const double b2 = 1 - b0 - b1;
        if (b0 < 0 || b1 < 0 || b2 < 0) continue;
        const double z = b0 * p[0].z() + b1 * p[1].z() + b2 * p[2].z();
        double& d = depth[std::size_t(y) * view.size + x];
        if (z <= d) continue;
        d = z;
        image.at<cv::Vec3b>(y, x) = colour;
      }
  }
  return image;
}

cv::Mat render_values(const geometry::Points& points, const Eigen::VectorXd& values, const View& view) {
  // rendering::splat_points from a distant camera (a 20x narrower angle than 'frame's sphere
  // needs: nearly orthographic, like render_mesh).
  const Camera cam = camera(view);
  const double distance = 20 * std::max(view.radius, 1e-12);
  const Eigen::Vector3d eye = view.centre + distance * cam.R.row(2).transpose();
  const rendering::PerspectiveCamera splat_camera =
      rendering::look_at({eye.x(), eye.y(), eye.z()}, {view.centre.x(), view.centre.y(), view.centre.z()}, {0, 1, 0},
                         0.92 * distance / std::max(view.radius, 1e-12), {view.size, view.size});
  const double scale = std::max(values.size() ? values.cwiseAbs().maxCoeff() : 0.0, 1e-300);
  torch::Tensor xyz = torch::empty({points.rows(), 3}, torch::kDouble);
  torch::Tensor rgb = torch::empty({points.rows(), 3}, torch::kDouble);
  auto p = xyz.accessor<double, 2>();
  auto c = rgb.accessor<double, 2>();
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const Eigen::Vector3d colour = diverging_colour(values(i) / scale);
    for (int k = 0; k < 3; ++k) {
      p[i][k] = points(i, k);
      c[i][k] = colour(k);
    }
  }
  rendering::PointSplatOptions options;
  options.radius = (view.size >= 512 ? 3.0 : 2.0) / std::max(view.size - 1, 1);  // 1.5 or 1 pixel
  options.points_per_pixel = 4;
  options.background = {1, 1, 1};
  return to_mat(rendering::splat_points(xyz, rgb, splat_camera, options));
}

void label(cv::Mat& image, const std::string& text) {
  // Scale 0.7, smaller when the text would run past the image's right edge.
  int baseline = 0;
  const int width = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, 0.7, 2, &baseline).width;
  const double scale = width > 0 ? std::min(0.7, 0.7 * (image.cols - 20) / double(width)) : 0.7;
  cv::putText(image, text, cv::Point(10, 28), cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 2, cv::LINE_AA);
}

cv::Mat to_mat(const torch::Tensor& image) {
  const torch::Tensor bytes = (image.to(torch::kDouble).clamp(0, 1) * 255).round().to(torch::kUInt8).contiguous();
  cv::Mat rgb(static_cast<int>(bytes.size(0)), static_cast<int>(bytes.size(1)), CV_8UC3, bytes.data_ptr<std::uint8_t>());
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);  // a copy: `bytes` dies here
  return bgr;
}

void write_png(const std::filesystem::path& path, const cv::Mat& image) {
  if (image.empty() || image.type() != CV_8UC3)
    throw std::invalid_argument("write_png: expected a non-empty 8-bit BGR image for " + path.string());
  cv::Mat rgb;
  cv::cvtColor(image, rgb, cv::COLOR_BGR2RGB);
  const torch::Tensor bytes = torch::from_blob(rgb.data, {rgb.rows, rgb.cols, 3}, torch::kUInt8);
  rendering::write_png(path, bytes.to(torch::kFloat) / 255);  // rounds back to the same bytes
}

cv::Mat scatter_plot(const std::vector<PlotPoint>& pts, const std::string& x_title,
                     const std::string& y_title, const std::string& title, bool log_x) {
  const int W = 900, H = 620, left = 90, right = 30, top = 50, bottom = 70;
  cv::Mat image(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  if (pts.empty()) return image;
  auto fx = [&](double x) { return log_x ? std::log10(std::max(x, 1e-12)) : x; };
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const auto& p : pts) {
    x0 = std::min(x0, fx(p.x)); x1 = std::max(x1, fx(p.x));
    y0 = std::min(y0, p.y); y1 = std::max(y1, p.y);
  }
  const double dx = std::max(x1 - x0, 1e-9), dy = std::max(y1 - y0, 1e-12);
  x0 -= 0.08 * dx; x1 += 0.25 * dx; y0 -= 0.08 * dy; y1 += 0.08 * dy;
  y0 = std::min(y0, 0.0);
  auto px = [&](double x) { return int(left + (fx(x) - x0) / (x1 - x0) * (W - left - right)); };
  auto py = [&](double y) { return int(H - bottom - (y - y0) / (y1 - y0) * (H - top - bottom)); };
  const cv::Scalar black(0, 0, 0), grid(225, 225, 225);
  for (int t = 0; t <= 5; ++t) {
    const double yv = y0 + (y1 - y0) * t / 5;
    cv::line(image, {left, py(yv)}, {W - right, py(yv)}, grid, 1);
    char text[32];
    std::snprintf(text, sizeof text, "%.3g", yv);
    cv::putText(image, text, {32, py(yv) + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1, cv::LINE_AA);
    const double xv = x0 + (x1 - x0) * t / 5;
    const double shown = log_x ? std::pow(10.0, xv) : xv;
    const int xp = int(left + (xv - x0) / (x1 - x0) * (W - left - right));
    cv::line(image, {xp, top}, {xp, H - bottom}, grid, 1);
    std::snprintf(text, sizeof text, "%.3g", shown);
    cv::putText(image, text, {xp - 20, H - bottom + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1, cv::LINE_AA);
  }
  cv::rectangle(image, {left, top}, {W - right, H - bottom}, black, 1);
  const cv::Scalar colours[] = {{200, 80, 20}, {30, 30, 220}, {40, 160, 40}, {160, 40, 160}, {20, 140, 200}};
  for (const auto& p : pts) {
    const cv::Point c(px(p.x), py(p.y));
    cv::circle(image, c, 6, colours[p.group % 5], cv::FILLED, cv::LINE_AA);
    cv::putText(image, p.label, c + cv::Point(8, -6), cv::FONT_HERSHEY_SIMPLEX, 0.42, colours[p.group % 5], 1, cv::LINE_AA);
  }
  cv::putText(image, title, {left, 32}, cv::FONT_HERSHEY_SIMPLEX, 0.7, black, 2, cv::LINE_AA);
  cv::putText(image, x_title, {W / 2 - 120, H - 20}, cv::FONT_HERSHEY_SIMPLEX, 0.55, black, 1, cv::LINE_AA);
  cv::Mat rotated;
  cv::Mat ylabel(30, 400, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(ylabel, y_title, {5, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.55, black, 1, cv::LINE_AA);
  cv::rotate(ylabel, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
  const int h = std::min(rotated.rows, H - top);
  rotated(cv::Rect(0, 0, rotated.cols, h)).copyTo(image(cv::Rect(2, top, rotated.cols, h)));
  return image;
}

}  // namespace vc3d::tools::surface
