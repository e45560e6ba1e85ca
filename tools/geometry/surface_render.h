#pragma once
// Pictures of the surface tools (no display or GPU needed): z-buffered triangles with two-sided
// Lambert shading (orthographic view; written here because VTK's offscreen rendering needs an
// OpenGL context, which a headless CI machine does not have), point clouds through
// rendering::splat_points, written with rendering::write_png; OpenCV images for labels and plots.

#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <torch/types.h>

#include "vc3d/geometry/types.h"

namespace vc3d::tools::surface {

/// A view: orthographic camera looking at `centre` from azimuth/elevation (degrees, y up),
/// fitting a sphere of `radius` into the image.
struct View {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double radius = 1.0;
  double azimuth_deg = 20.0;
  double elevation_deg = 15.0;
  int size = 512;  // square image side (pixels)
};

/// A view framing `points` (bbox centre, half diagonal).
View frame(const geometry::Points& points, int size = 512);

/// Shaded mesh on a white background (BGR, 8-bit).
cv::Mat render_mesh(const geometry::TriangleMesh& mesh, const View& view);

/// Point splats coloured by `values` on a diverging map (blue < 0, grey 0, red > 0, scaled by
/// max |value|) on a white background.
cv::Mat render_values(const geometry::Points& points, const Eigen::VectorXd& values, const View& view);

/// RGB in [0, 1] of the diverging map for value v / scale in [-1, 1].
Eigen::Vector3d diverging_colour(double t);

/// Draws `text` at the top-left corner.
void label(cv::Mat& image, const std::string& text);

/// An 8-bit BGR image of a float (H, W, 3) RGB image in [0, 1] (clamped, rounded).
cv::Mat to_mat(const torch::Tensor& image);

/// Writes an 8-bit BGR image as a PNG with rendering::write_png (atomic); throws
/// std::invalid_argument for another image type, std::runtime_error on failure.
void write_png(const std::filesystem::path& path, const cv::Mat& image);

/// A scatter plot (x log-scaled when log_x) with labelled points, axes and titles.
struct PlotPoint {
  double x = 0, y = 0;
  std::string label;
  int group = 0;  // colour group
};
cv::Mat scatter_plot(const std::vector<PlotPoint>& points, const std::string& x_title,
                     const std::string& y_title, const std::string& title, bool log_x);

}  // namespace vc3d::tools::surface
