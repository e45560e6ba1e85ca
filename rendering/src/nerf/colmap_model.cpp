#include "vc3d/rendering/nerf/colmap_model.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "vc3d/common/input_error.h"

namespace vc3d::rendering::nerf {
namespace fs = std::filesystem;
namespace {

[[noreturn]] void fail(const fs::path& file, const std::string& what) {
  throw InputError(file.string() + ": " + what);
}

// Parameter count of each supported model; -1 for a model id COLMAP has that vc3d refuses.
int parameter_count(ColmapCameraModel m) {
  switch (m) {
    case ColmapCameraModel::simple_pinhole: return 3;
    case ColmapCameraModel::pinhole: return 4;
    case ColmapCameraModel::simple_radial: return 4;
    case ColmapCameraModel::radial: return 5;
    case ColmapCameraModel::opencv: return 8;
  }
  return -1;
}

const char* kSupported = "SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV";

// COLMAP's model ids 0..10; the names of those vc3d does not read, for the error message.
const char* kColmapModelNames[] = {"SIMPLE_PINHOLE", "PINHOLE", "SIMPLE_RADIAL", "RADIAL",
                                   "OPENCV", "OPENCV_FISHEYE", "FULL_OPENCV", "FOV",
                                   "SIMPLE_RADIAL_FISHEYE", "RADIAL_FISHEYE", "THIN_PRISM_FISHEYE"};

ColmapCameraModel model_from_id(std::int64_t id, const fs::path& file, const std::string& where) {
  if (id >= 0 && id <= 4) return static_cast<ColmapCameraModel>(id);
  const std::string name = id >= 0 && id <= 10 ? std::string(kColmapModelNames[id]) + " (id " +
                                                     std::to_string(id) + ")"
                                               : "id " + std::to_string(id);
  fail(file, where + ": camera model " + name + " is not supported, expected one of " + kSupported);
}

ColmapCameraModel model_from_name(const std::string& name, const fs::path& file,
                                  const std::string& where) {
  for (int id = 0; id <= 4; ++id)
    if (name == kColmapModelNames[id]) return static_cast<ColmapCameraModel>(id);
  fail(file, where + ": camera model '" + name + "' is not supported, expected one of " + kSupported);
}

// The general form of a model's parameters, checked.
PixelCamera make_intrinsics(ColmapCameraModel model, std::int64_t width, std::int64_t height,
                            const std::vector<double>& p, const fs::path& file,
                            const std::string& where) {
  for (double v : p)
    if (!std::isfinite(v)) fail(file, where + ": a camera parameter is not finite");
  if (width <= 0 || height <= 0 || width > (1 << 20) || height > (1 << 20))
    fail(file, where + ": image size " + std::to_string(width) + "x" + std::to_string(height) +
                   ", expected positive (and below 2^20)");
  PixelCamera c;
  c.width = static_cast<int>(width);
  c.height = static_cast<int>(height);
  switch (model) {
    case ColmapCameraModel::simple_pinhole:
    case ColmapCameraModel::simple_radial:
    case ColmapCameraModel::radial:
      c.fx = c.fy = p[0];
      c.cx = p[1];
      c.cy = p[2];
      if (model != ColmapCameraModel::simple_pinhole) c.k1 = p[3];
      if (model == ColmapCameraModel::radial) c.k2 = p[4];
      break;
    case ColmapCameraModel::pinhole:
    case ColmapCameraModel::opencv:
      c.fx = p[0];
      c.fy = p[1];
      c.cx = p[2];
      c.cy = p[3];
      if (model == ColmapCameraModel::opencv) {
        c.k1 = p[4];
        c.k2 = p[5];
        c.p1 = p[6];
        c.p2 = p[7];
      }
      break;
  }
  if (!(c.fx > 0) || !(c.fy > 0))
    fail(file, where + ": focal length (" + std::to_string(c.fx) + ", " + std::to_string(c.fy) +
                   "), expected positive");
  return c;
}

ColmapImage make_image(std::int64_t id, const std::array<double, 4>& q, const std::array<double, 3>& t,
                       std::int64_t camera_id, const std::string& name, const fs::path& file) {
  const std::string where = "image " + std::to_string(id) + " ('" + name + "')";
  double n2 = 0;
  for (double v : q) {
    if (!std::isfinite(v)) fail(file, where + ": quaternion has a non-finite component");
    n2 += v * v;
  }
  if (!(n2 > 1e-12)) fail(file, where + ": quaternion is zero, expected a unit quaternion");
  for (double v : t)
    if (!std::isfinite(v)) fail(file, where + ": translation has a non-finite component");
  if (name.empty()) fail(file, where + ": empty image name");
  if (camera_id < 0 || camera_id > 0xffffffffLL)
    fail(file, where + ": camera id " + std::to_string(camera_id) + " out of range");
  ColmapImage im;
  const double n = std::sqrt(n2);
  for (int k = 0; k < 4; ++k) im.q_world_to_camera[k] = q[k] / n;
  im.t_world_to_camera = t;
  im.camera_id = static_cast<std::uint32_t>(camera_id);
  im.name = name;
  return im;
}

// ---- binary files: little-endian, as COLMAP writes them on every platform it supports --------

class BinaryReader {
 public:
  explicit BinaryReader(const fs::path& file) : file_(file), in_(file, std::ios::binary) {
    if (!in_) fail(file, "missing or unreadable");
    in_.seekg(0, std::ios::end);
    size_ = static_cast<std::uint64_t>(in_.tellg());
    in_.seekg(0);
  }
  template <typename T>
  T read(const char* what) {
    T v;
    in_.read(reinterpret_cast<char*>(&v), sizeof(T));
    if (!in_) fail(file_, std::string("truncated (reading ") + what + ")");
    pos_ += sizeof(T);
    return v;
  }
  std::string read_string(const char* what) {
    std::string s;
    char c;
    while (true) {
      if (!in_.get(c)) fail(file_, std::string("truncated (reading ") + what + ")");
      ++pos_;
      if (c == '\0') return s;
      s.push_back(c);
      if (s.size() > 4096) fail(file_, std::string(what) + " longer than 4096 bytes");
    }
  }
  void skip(std::uint64_t n, const char* what) {
    if (n > remaining()) fail(file_, std::string("truncated (skipping ") + what + ")");
    in_.seekg(static_cast<std::streamoff>(n), std::ios::cur);
    pos_ += n;
  }
  // Refuses a count whose records (at least `record` bytes each) cannot fit in the file.
  std::uint64_t read_count(std::uint64_t record, const char* what) {
    const auto n = read<std::uint64_t>(what);
    if (record > 0 && n > remaining() / record)
      fail(file_, std::string(what) + " = " + std::to_string(n) + " records of " +
                      std::to_string(record) + "+ bytes exceed the file's remaining " +
                      std::to_string(remaining()) + " bytes (truncated or corrupt)");
    return n;
  }
  std::uint64_t remaining() const { return size_ - pos_; }
  const fs::path& file() const { return file_; }

 private:
  fs::path file_;
  std::ifstream in_;
  std::uint64_t size_ = 0, pos_ = 0;
};

void read_cameras_bin(const fs::path& file, ColmapModel& model) {
  BinaryReader r(file);
  const auto n = r.read_count(4 + 4 + 8 + 8, "number of cameras");
  for (std::uint64_t i = 0; i < n; ++i) {
    const auto id = r.read<std::uint32_t>("camera_id");
    const auto model_id = r.read<std::int32_t>("model_id");
    const std::string where = "camera " + std::to_string(id);
    const ColmapCameraModel m = model_from_id(model_id, file, where);
    const auto w = r.read<std::uint64_t>("width");
    const auto h = r.read<std::uint64_t>("height");
    std::vector<double> p(parameter_count(m));
    for (auto& v : p) v = r.read<double>("camera parameters");
    if (model.cameras.count(id)) fail(file, where + ": camera id appears twice");
    model.cameras[id] = ColmapCamera{m, make_intrinsics(m, static_cast<std::int64_t>(std::min<std::uint64_t>(w, 1ull << 40)),
                                                        static_cast<std::int64_t>(std::min<std::uint64_t>(h, 1ull << 40)), p, file, where)};
  }
  if (r.remaining() != 0) fail(file, std::to_string(r.remaining()) + " trailing bytes after the cameras");
}

void read_images_bin(const fs::path& file, ColmapModel& model) {
  BinaryReader r(file);
  // image_id, q (4 doubles), t (3 doubles), camera_id, a name of >= 1 byte, num_points2D.
  const auto n = r.read_count(4 + 7 * 8 + 4 + 1 + 8, "number of images");
  for (std::uint64_t i = 0; i < n; ++i) {
    const auto id = r.read<std::uint32_t>("image_id");
    std::array<double, 4> q;
    for (auto& v : q) v = r.read<double>("quaternion");
    std::array<double, 3> t;
    for (auto& v : t) v = r.read<double>("translation");
    const auto camera_id = r.read<std::uint32_t>("camera_id");
    const std::string name = r.read_string("image name");
    const auto n2d = r.read_count(8 + 8 + 8, "number of 2D points");
    r.skip(n2d * 24, "2D points");
    model.images.push_back(make_image(id, q, t, camera_id, name, file));
  }
  if (r.remaining() != 0) fail(file, std::to_string(r.remaining()) + " trailing bytes after the images");
}

void read_points_bin(const fs::path& file, ColmapModel& model) {
  BinaryReader r(file);
  // point3D_id, xyz, rgb, error, track_length.
  const auto n = r.read_count(8 + 24 + 3 + 8 + 8, "number of points");
  std::vector<double> xyz;
  xyz.reserve(3 * n);
  for (std::uint64_t i = 0; i < n; ++i) {
    const auto id = r.read<std::uint64_t>("point3D_id");
    for (int k = 0; k < 3; ++k) {
      const double v = r.read<double>("point position");
      if (!std::isfinite(v)) fail(file, "point " + std::to_string(id) + ": non-finite position");
      xyz.push_back(v);
    }
    r.skip(3 + 8, "point colour and error");
    const auto track = r.read_count(8, "track length");
    r.skip(track * 8, "track");
  }
  if (r.remaining() != 0) fail(file, std::to_string(r.remaining()) + " trailing bytes after the points");
  model.points = torch::from_blob(xyz.data(), {static_cast<std::int64_t>(n), 3}, torch::kDouble).clone();
}

// ---- text files: '#' comments, whitespace-separated fields --------------------------------

// Lines that are not comments, with their 1-based line numbers; blank lines are kept (the 2D
// point line of images.txt may be empty).
std::vector<std::pair<int, std::string>> text_lines(const fs::path& file) {
  std::ifstream in(file);
  if (!in) fail(file, "missing or unreadable");
  std::vector<std::pair<int, std::string>> out;
  std::string line;
  int no = 0;
  while (std::getline(in, line)) {
    ++no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto first = line.find_first_not_of(" \t");
    if (first != std::string::npos && line[first] == '#') continue;
    out.emplace_back(no, line);
  }
  return out;
}

bool blank(const std::string& s) { return s.find_first_not_of(" \t") == std::string::npos; }

// Reads one number of type T from `s`, refusing trailing garbage in the token.
template <typename T>
T field(std::istringstream& s, const fs::path& file, int line, const char* what) {
  std::string token;
  if (!(s >> token)) fail(file, "line " + std::to_string(line) + ": missing " + what);
  std::istringstream t(token);
  T v;
  if (!(t >> v) || t.peek() != std::char_traits<char>::eof())
    fail(file, "line " + std::to_string(line) + ": " + what + " '" + token + "' is not a number");
  return v;
}

void read_cameras_txt(const fs::path& file, ColmapModel& model) {
  for (const auto& [no, line] : text_lines(file)) {
    if (blank(line)) continue;
    std::istringstream s(line);
    const auto id = field<std::int64_t>(s, file, no, "CAMERA_ID");
    std::string name;
    if (!(s >> name)) fail(file, "line " + std::to_string(no) + ": missing MODEL");
    const std::string where = "line " + std::to_string(no) + ", camera " + std::to_string(id);
    const ColmapCameraModel m = model_from_name(name, file, where);
    const auto w = field<std::int64_t>(s, file, no, "WIDTH");
    const auto h = field<std::int64_t>(s, file, no, "HEIGHT");
    std::vector<double> p(parameter_count(m));
    for (auto& v : p) v = field<double>(s, file, no, "PARAMS");
    std::string extra;
    if (s >> extra)
      fail(file, where + ": more parameters than " + name + "'s " +
                     std::to_string(parameter_count(m)));
    if (id < 0 || id > 0xffffffffLL) fail(file, where + ": camera id out of range");
    if (model.cameras.count(static_cast<std::uint32_t>(id))) fail(file, where + ": camera id appears twice");
    model.cameras[static_cast<std::uint32_t>(id)] = ColmapCamera{m, make_intrinsics(m, w, h, p, file, where)};
  }
}

void read_images_txt(const fs::path& file, ColmapModel& model) {
  const auto lines = text_lines(file);
  std::size_t i = 0;
  while (i < lines.size()) {
    const auto& [no, line] = lines[i];
    if (blank(line)) {
      ++i;
      continue;
    }
    std::istringstream s(line);
    const auto id = field<std::int64_t>(s, file, no, "IMAGE_ID");
    std::array<double, 4> q;
    for (auto& v : q) v = field<double>(s, file, no, "quaternion (QW QX QY QZ)");
    std::array<double, 3> t;
    for (auto& v : t) v = field<double>(s, file, no, "translation (TX TY TZ)");
    const auto camera_id = field<std::int64_t>(s, file, no, "CAMERA_ID");
    std::string name;
    std::getline(s >> std::ws, name);
    while (!name.empty() && (name.back() == ' ' || name.back() == '\t')) name.pop_back();
    if (name.empty()) fail(file, "line " + std::to_string(no) + ": missing NAME");
    model.images.push_back(make_image(id, q, t, camera_id, name, file));
    i += 2;  // the POINTS2D line, possibly empty, follows every image line
  }
}

void read_points_txt(const fs::path& file, ColmapModel& model) {
  std::vector<double> xyz;
  for (const auto& [no, line] : text_lines(file)) {
    if (blank(line)) continue;
    std::istringstream s(line);
    field<std::int64_t>(s, file, no, "POINT3D_ID");
    for (int k = 0; k < 3; ++k) {
      const double v = field<double>(s, file, no, "X Y Z");
      if (!std::isfinite(v)) fail(file, "line " + std::to_string(no) + ": non-finite position");
      xyz.push_back(v);
    }
  }
  const auto n = static_cast<std::int64_t>(xyz.size() / 3);
  model.points = torch::from_blob(xyz.data(), {n, 3}, torch::kDouble).clone();
}

}  // namespace

std::string to_string(ColmapCameraModel model) { return kColmapModelNames[static_cast<int>(model)]; }

ColmapModel read_colmap_model(const fs::path& dir) {
  if (!fs::is_directory(dir)) fail(dir, "COLMAP model folder not found");
  const auto has = [&](const char* ext) {
    return fs::exists(dir / (std::string("cameras") + ext)) &&
           fs::exists(dir / (std::string("images") + ext));
  };
  ColmapModel model;
  if (has(".bin")) {
    read_cameras_bin(dir / "cameras.bin", model);
    read_images_bin(dir / "images.bin", model);
    if (fs::exists(dir / "points3D.bin")) read_points_bin(dir / "points3D.bin", model);
  } else if (has(".txt")) {
    read_cameras_txt(dir / "cameras.txt", model);
    read_images_txt(dir / "images.txt", model);
    if (fs::exists(dir / "points3D.txt")) read_points_txt(dir / "points3D.txt", model);
  } else {
    const char* missing = fs::exists(dir / "cameras.bin")   ? "images.bin"
                          : fs::exists(dir / "cameras.txt") ? "images.txt"
                          : fs::exists(dir / "images.txt")  ? "cameras.txt"
                                                            : "cameras.bin";
    fail(dir / missing,
         std::string("missing (a COLMAP model needs cameras and images as .bin, or as .txt") +
             ", in " + dir.string() + ")");
  }
  if (!model.points.defined()) model.points = torch::zeros({0, 3}, torch::kDouble);
  if (model.images.empty())
    fail(dir / (has(".bin") ? "images.bin" : "images.txt"), "holds no registered image");
  for (const auto& im : model.images)
    if (!model.cameras.count(im.camera_id))
      fail(dir / (has(".bin") ? "images.bin" : "images.txt"),
           "image '" + im.name + "' names camera " + std::to_string(im.camera_id) +
               ", which the cameras file does not define");
  return model;
}

torch::Tensor quaternion_to_rotation(const std::array<double, 4>& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return torch::tensor({1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)},
                       torch::kDouble)
      .view({3, 3});
}

torch::Tensor camera_to_world_opengl(const ColmapImage& image) {
  const torch::Tensor R = quaternion_to_rotation(image.q_world_to_camera);
  const torch::Tensor t = torch::tensor({image.t_world_to_camera[0], image.t_world_to_camera[1],
                                         image.t_world_to_camera[2]},
                                        torch::kDouble);
  const torch::Tensor Rt = R.transpose(0, 1);
  auto m = torch::eye(4, torch::kDouble);
  // OpenCV camera (x right, y down, z forward) -> OpenGL (x right, y up, z backward).
  m.index_put_({torch::indexing::Slice(0, 3), torch::indexing::Slice(0, 3)},
               Rt * torch::tensor({1.0, -1.0, -1.0}, torch::kDouble).view({1, 3}));
  m.index_put_({torch::indexing::Slice(0, 3), 3}, -torch::matmul(Rt, t));
  return m;
}

}  // namespace vc3d::rendering::nerf
