// libFuzzer target: the PCD, XYZ, PWN, OFF and OBJ readers (point_io.h) through read_points and
// read_mesh. The first byte picks the format, the rest is the file.
// Expected: a PointCloud / TriangleMesh, or std::runtime_error / std::invalid_argument.
#include <stdexcept>

#include "fuzz_common.h"
#include "vc3d/geometry/point_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  static const char* const kExtensions[] = {"pcd", "xyz", "pwn", "off", "obj"};
  const auto path = vc3d::fuzz::scratch() / (std::string("input.") + kExtensions[data[0] % 5]);
  vc3d::fuzz::write_bytes(path, data + 1, size - 1);
  try {
    const auto cloud = vc3d::geometry::read_points(path);
    (void)cloud.points.sum();
  } catch (const std::runtime_error&) {
  } catch (const std::invalid_argument&) {
  }
  if (data[0] % 5 >= 3) {
    try {
      const auto mesh = vc3d::geometry::read_mesh(path);
      (void)mesh.vertices.sum();
    } catch (const std::runtime_error&) {
    } catch (const std::invalid_argument&) {
    }
  }
  return 0;
}
