#include "photo.h"

#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vc3d/common/input_error.h"

namespace vc3d::rendering::nerf::detail {

cv::Mat read_photo(const std::filesystem::path& file, const std::array<float, 3>& background,
                   const std::string& named_by) {
  const auto fail = [&](const std::string& what) { throw InputError(file.string() + ": " + what); };
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) fail("missing or unreadable image (" + named_by + ")");
  const cv::Mat raw = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
  if (raw.empty()) fail("missing or unreadable image (" + named_by + ")");
  if (raw.channels() != 1 && raw.channels() != 3 && raw.channels() != 4)
    fail("has " + std::to_string(raw.channels()) + " channels, expected grey, RGB or RGBA");
  if (raw.depth() != CV_8U && raw.depth() != CV_16U) fail("expected an 8- or 16-bit image");
  cv::Mat img;
  raw.convertTo(img, CV_32F, raw.depth() == CV_8U ? 1.0 / 255.0 : 1.0 / 65535.0);
  std::vector<cv::Mat> ch;
  cv::split(img, ch);  // B, G, R(, A), or grey
  if (ch.size() == 1) ch = {ch[0], ch[0], ch[0]};
  std::vector<cv::Mat> rgb(3);
  for (int c = 0; c < 3; ++c) {
    const cv::Mat& src = ch[2 - c];
    rgb[c] = ch.size() == 4 ? cv::Mat(src.mul(ch[3]) + (1.0f - ch[3]) * background[c]) : src;
  }
  cv::Mat merged;
  cv::merge(rgb, merged);
  return merged;
}

torch::Tensor photo_tensor(const cv::Mat& rgb, int width, int height) {
  cv::Mat resized = rgb;
  if (rgb.cols != width || rgb.rows != height)
    cv::resize(rgb, resized, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  return torch::from_blob(resized.data, {height, width, 3}, torch::kFloat).clone().clamp(0, 1);
}

std::filesystem::path path_inside(const std::filesystem::path& base, const std::string& written,
                                  const std::filesystem::path& source,
                                  const std::string& where, bool png_if_bare) {
  const auto fail = [&](const std::string& what) { throw InputError(source.string() + ": " + where + ": " + what); };
  if (written.empty()) fail("empty image path");
  const std::filesystem::path rel(written);
  if (rel.is_absolute() || rel.has_root_name() || rel.has_root_directory())
    fail("image path '" + written + "' is absolute, expected a path inside " + base.string());
  const std::filesystem::path normal = rel.lexically_normal();
  if (normal.empty() || *normal.begin() == ".." || normal == ".")
    fail("image path '" + written + "' leaves " + base.string());
  std::filesystem::path out = normal;
  if (png_if_bare && !out.has_extension()) out += ".png";
  return out;
}

}  // namespace vc3d::rendering::nerf::detail
