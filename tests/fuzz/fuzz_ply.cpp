// libFuzzer target: the PLY reader (ASCII and binary; points and meshes) through its public API.
// Expected: a PointCloud / TriangleMesh, or std::runtime_error / std::invalid_argument.
#include <stdexcept>

#include "fuzz_common.h"
#include "vc3d/geometry/ply_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = vc3d::fuzz::scratch() / "input.ply";
  vc3d::fuzz::write_bytes(path, data, size);
  try {
    const auto cloud = vc3d::geometry::read_ply_points(path);
    (void)cloud.points.sum();
  } catch (const std::runtime_error&) {
  } catch (const std::invalid_argument&) {
  }
  try {
    const auto mesh = vc3d::geometry::read_ply_mesh(path);
    (void)mesh.vertices.sum();
  } catch (const std::runtime_error&) {
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
