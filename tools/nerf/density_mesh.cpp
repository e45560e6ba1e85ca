#include "density_mesh.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include <torch/nn/functional/pooling.h>

#include "vc3d/geometry/grid.h"
#include "vc3d/geometry/marching_cubes.h"
#include "vc3d/rendering/nerf/memory_estimate.h"

namespace vc3d::tools::nerf {
namespace {

namespace rn = vc3d::rendering::nerf;

void validate(const DensityMeshOptions& o) {
  if (o.resolution < 8 || o.resolution > 4096)
    throw std::invalid_argument("export-mesh resolution = " + std::to_string(o.resolution) +
                                ", expected in [8, 4096]");
  if (!(o.threshold > 0) || !std::isfinite(o.threshold))
    throw std::invalid_argument("export-mesh threshold = " + std::to_string(o.threshold) +
                                ", expected a positive density");
  if (o.block_size < 2 || o.block_size > 32)
    throw std::invalid_argument("export-mesh block_size = " + std::to_string(o.block_size) +
                                ", expected in [2, 32]");
  if (o.chunk < 1) throw std::invalid_argument("export-mesh chunk must be >= 1");
}

// Costs of estimate_density_mesh_memory, measured with /usr/bin/time -f %M on
// `vc3d-nerf export-mesh --config configs/nerf_lego_fast.yaml --threads 2` (the shipped lego
// weights; peak RSS): resolution 64 / 256 / 512 -> 279 / 365 / 788 MiB, with 30,880 / 723,956 /
// 3,085,468 triangles and 79,360 / 2,768,384 / 18,756,608 sampled vertices. Resolution 64 is
// the process itself (libtorch, the model, the occupancy grid's tables).
//
// Per triangle: the mesh's faces and vertices, marching cubes' edge-keyed vertex map, the edge
// count of the open-edge check and the PLY's buffer: between 256 and 512, 442.6 MB more, of
// which 128 MB are the sampled values (8 bytes a vertex) -> 133 bytes for each of the 2.36 M
// more triangles.
constexpr double kTriangleBytes = 135;
// Triangles per resolution^2 (the surface in voxel units): the lego has 7.5 / 11.0 / 11.8 at 64 /
// 256 / 512 (more detail resolved as the grid refines); 16 leaves a margin for busier scenes.
// No more than kTrianglesPerVertex per sampled vertex (marching cubes makes at most 5 per cell,
// far fewer on average: 0.16 to 0.39 on the lego).
constexpr double kTrianglesPerArea = 16, kTrianglesPerVertex = 4;
// Per sampled vertex: its value (double); per block: block_slot (int32), tile_value (double),
// the active flag; per sampled block its base (3 x int64).
constexpr double kValueBytes = 8, kBlockBytes = 12.125, kSampledBlockBytes = 24;
// Per occupancy cell: the occupied flags as floats, max_pool3d's output, its int64 copy, the
// three cumsums' temporaries and the summed-volume table (int64).
constexpr double kOccupancyCellBytes = 4 + 4 + 8 + 3 * 8 + 8;
// Per point of a chunk: its block-local index and position (int64 and double x 3), the float
// copy the field reads, and sigma as float and double.
constexpr double kChunkPointBytes = 24 + 24 + 12 + 4 + 8;

// The grid of vertices and its blocks over `aabb` plus one voxel on every side (no values yet).
geometry::SparseGrid make_layout(const std::array<double, 6>& aabb, const DensityMeshOptions& options) {
  validate(options);
  double longest = 0;
  for (int a = 0; a < 3; ++a) {
    if (!(aabb[a + 3] > aabb[a]) || !std::isfinite(aabb[a]) || !std::isfinite(aabb[a + 3]))
      throw std::invalid_argument("export-mesh box: min " + std::to_string(aabb[a]) + " and max " +
                                  std::to_string(aabb[a + 3]) + " on axis " + std::to_string(a) +
                                  ", expected finite with min < max");
    longest = std::max(longest, aabb[a + 3] - aabb[a]);
  }
  geometry::SparseGrid sg;
  sg.grid.voxel_size = longest / options.resolution;
  for (int a = 0; a < 3; ++a) {
    const double side = aabb[a + 3] - aabb[a];
    sg.grid.cells[a] = static_cast<int>(std::ceil(side / sg.grid.voxel_size - 1e-9)) + 2;
    sg.grid.origin[a] = 0.5 * (aabb[a] + aabb[a + 3]) - 0.5 * sg.grid.cells[a] * sg.grid.voxel_size;
  }
  sg.block_size = options.block_size;
  const Eigen::Vector3i n = sg.grid.vertices();
  for (int a = 0; a < 3; ++a) sg.blocks[a] = (n[a] + options.block_size - 1) / options.block_size;
  return sg;
}

// Per block (x fastest): whether it overlaps an occupied cell of `grid` or one of its
// neighbours (a summed-volume table answers each block in O(1)).
std::vector<bool> occupied_blocks(const geometry::SparseGrid& sg, const rn::OccupancyGrid& grid) {
  namespace F = torch::nn::functional;
  const int G = grid.options().resolution;
  const auto& box = grid.options().aabb;
  const torch::Tensor occ = grid.occupied().to(torch::kFloat).view({1, 1, G, G, G});
  const torch::Tensor dilated = F::max_pool3d(occ, F::MaxPool3dFuncOptions(3).stride(1).padding(1))
                                    .view({G, G, G})
                                    .to(torch::kLong);
  // table[x + 1][y + 1][z + 1] = number of dilated-occupied cells in [0, x] x [0, y] x [0, z].
  torch::Tensor table = torch::zeros({G + 1, G + 1, G + 1}, torch::kLong);
  table.slice(0, 1).slice(1, 1).slice(2, 1).copy_(dilated.cumsum(0).cumsum(1).cumsum(2));
  const auto t = table.accessor<std::int64_t, 3>();
  const int B = sg.block_size;
  const Eigen::Vector3i n = sg.held();
  std::vector<bool> out(std::size_t(sg.blocks.prod()), false);
  for (int bz = 0; bz < sg.blocks.z(); ++bz)
    for (int by = 0; by < sg.blocks.y(); ++by)
      for (int bx = 0; bx < sg.blocks.x(); ++bx) {
        const int b[3] = {bx, by, bz};
        int lo[3], hi[3];
        bool inside = true;
        for (int a = 0; a < 3; ++a) {
          // The block's world extent, one voxel past its last vertex (the cells it starts).
          const int i0 = b[a] * B, i1 = std::min((b[a] + 1) * B, n[a] - 1);
          const double x0 = sg.grid.origin[a] + sg.grid.voxel_size * i0;
          const double x1 = sg.grid.origin[a] + sg.grid.voxel_size * i1;
          const double cell = (box[a + 3] - box[a]) / G;
          lo[a] = static_cast<int>(std::floor((x0 - box[a]) / cell));
          hi[a] = static_cast<int>(std::floor((x1 - box[a]) / cell));
          if (hi[a] < 0 || lo[a] >= G) inside = false;
          lo[a] = std::max(lo[a], 0);
          hi[a] = std::min(hi[a], G - 1);
        }
        if (!inside) continue;
        const std::int64_t count = t[hi[0] + 1][hi[1] + 1][hi[2] + 1] - t[lo[0]][hi[1] + 1][hi[2] + 1] -
                                   t[hi[0] + 1][lo[1]][hi[2] + 1] - t[hi[0] + 1][hi[1] + 1][lo[2]] +
                                   t[lo[0]][lo[1]][hi[2] + 1] + t[lo[0]][hi[1] + 1][lo[2]] +
                                   t[hi[0] + 1][lo[1]][lo[2]] - t[lo[0]][lo[1]][lo[2]];
        out[(std::size_t(bz) * sg.blocks.y() + by) * sg.blocks.x() + bx] = count > 0;
      }
  return out;
}

common::MemoryEstimate estimate_for(const rn::RadianceField& field, const geometry::SparseGrid& sg,
                                    const std::vector<bool>& active, const rn::OccupancyGrid* grid,
                                    const DensityMeshOptions& options) {
  const double per_block = std::pow(double(options.block_size), 3);
  const double blocks = double(sg.blocks.prod());
  const double sampled = double(std::count(active.begin(), active.end(), true));
  const double vertices = sampled * per_block;
  const double r = options.resolution;
  const double triangles = std::min(kTrianglesPerArea * r * r, kTrianglesPerVertex * vertices);
  const double chunk = std::max<double>(double(options.chunk), per_block);
  const auto field_options = rn::field_options(field);
  const double per_point = kChunkPointBytes + (field_options ? rn::bytes_per_sample(*field_options, false) : 0.0);
  const double cells = grid ? std::pow(double(grid->options().resolution), 3) : 0.0;
  common::MemoryEstimate e;
  e.bytes = common::saturate_bytes(vertices * kValueBytes + blocks * kBlockBytes + sampled * kSampledBlockBytes +
                                   cells * kOccupancyCellBytes + chunk * per_point + triangles * kTriangleBytes);
  e.what = "export-mesh --resolution " + std::to_string(options.resolution);
  std::ostringstream d;
  d << common::format_count(vertices) << " of " << common::format_count(double(sg.grid.vertex_count())) << " grid vertices sampled x 8 bytes, up to "
    << common::format_count(triangles) << " triangles x " << common::format_count(kTriangleBytes) << " bytes, chunks of " << common::format_count(chunk)
    << " points x " << common::format_count(per_point) << " bytes";
  e.detail = d.str();
  return e;
}

}  // namespace

common::MemoryEstimate estimate_density_mesh_memory(const rn::RadianceField& field, const std::array<double, 6>& aabb,
                                                    const rn::OccupancyGrid* grid,
                                                    const DensityMeshOptions& options) {
  const geometry::SparseGrid sg = make_layout(aabb, options);
  const std::size_t n_blocks = std::size_t(sg.blocks.prod());
  return estimate_for(field, sg, grid ? occupied_blocks(sg, *grid) : std::vector<bool>(n_blocks, true), grid,
                      options);
}

DensityMesh extract_density_mesh(rn::RadianceField& field, const std::array<double, 6>& aabb,
                                 const rn::OccupancyGrid* grid, const rn::SceneTransform& transform,
                                 const DensityMeshOptions& options) {
  geometry::SparseGrid sg = make_layout(aabb, options);
  const int B = options.block_size;
  const std::size_t n_blocks = std::size_t(sg.blocks.prod());
  const std::vector<bool> active = grid ? occupied_blocks(sg, *grid) : std::vector<bool>(n_blocks, true);
  // Refused before the values are allocated and the field sampled.
  common::require_memory(estimate_for(field, sg, active, grid, options));
  sg.block_slot.assign(n_blocks, -1);
  sg.tile_value.assign(n_blocks, 0.0);  // f = -sigma: zero density, outside the surface
  std::vector<std::int64_t> bases;      // per slot: the block's first vertex (x, y, z)
  for (std::size_t b = 0; b < n_blocks; ++b) {
    if (!active[b]) continue;
    sg.block_slot[b] = static_cast<std::int32_t>(bases.size() / 3);
    const std::int64_t bx = b % sg.blocks.x(), by = (b / sg.blocks.x()) % sg.blocks.y(),
                       bz = b / (std::size_t(sg.blocks.x()) * sg.blocks.y());
    bases.insert(bases.end(), {bx * B, by * B, bz * B});
  }
  const std::int64_t slots = static_cast<std::int64_t>(bases.size() / 3);
  const std::int64_t per_block = std::int64_t(B) * B * B;
  sg.values.resize(std::size_t(slots * per_block));
  // Vertex offsets inside a block, x fastest: (B^3, 3).
  const torch::Tensor r = torch::arange(B, torch::kLong);
  const auto mesh = torch::meshgrid({r, r, r}, "ij");  // z, y, x
  const torch::Tensor local = torch::stack({mesh[2].flatten(), mesh[1].flatten(), mesh[0].flatten()}, 1);
  const torch::Tensor base = torch::from_blob(bases.data(), {slots, 3}, torch::kLong);
  const torch::Tensor origin = torch::tensor({sg.grid.origin.x(), sg.grid.origin.y(), sg.grid.origin.z()},
                                             torch::kDouble);
  const float slack = 1e-6f * float(sg.grid.voxel_size);
  const torch::Tensor lo = torch::tensor({float(aabb[0]), float(aabb[1]), float(aabb[2])}) - slack;
  const torch::Tensor hi = torch::tensor({float(aabb[3]), float(aabb[4]), float(aabb[5])}) + slack;
  torch::NoGradGuard no_grad;
  field.eval();
  const std::int64_t blocks_per_chunk = std::max<std::int64_t>(1, options.chunk / per_block);
  for (std::int64_t s0 = 0; s0 < slots; s0 += blocks_per_chunk) {
    const std::int64_t s1 = std::min(slots, s0 + blocks_per_chunk);
    const torch::Tensor idx = base.slice(0, s0, s1).unsqueeze(1) + local.unsqueeze(0);  // (S, B^3, 3)
    const torch::Tensor points =
        (origin + idx.to(torch::kDouble) * sg.grid.voxel_size).view({-1, 3}).to(torch::kFloat);
    // Outside the box the density is taken as zero, so a surface the box cuts is closed on the
    // grid's border whatever the field holds there (a contracted scene's field goes on).
    const torch::Tensor outside = ((points < lo) | (points > hi)).any(1);
    const torch::Tensor sigma =
        field.density(points).masked_fill(outside, 0.0f).to(torch::kDouble).contiguous();
    const double* p = sigma.data_ptr<double>();
    for (std::int64_t i = 0; i < sigma.numel(); ++i) sg.values[std::size_t(s0 * per_block + i)] = -p[i];
  }
  geometry::MarchingCubesOptions mc;
  mc.iso_value = -options.threshold;
  mc.mesh_tiles = true;
  DensityMesh out;
  out.mesh = geometry::marching_cubes(sg, mc);
  out.evaluated = slots * per_block;
  out.grid_vertices = sg.grid.vertex_count();
  for (Eigen::Index v = 0; v < out.mesh.vertices.rows(); ++v)
    for (int a = 0; a < 3; ++a)
      out.mesh.vertices(v, a) = out.mesh.vertices(v, a) / transform.scale + transform.centre[a];
  std::unordered_map<std::uint64_t, int> uses;  // undirected edge (a < b) -> triangles using it
  uses.reserve(std::size_t(out.mesh.faces.rows()) * 3 / 2);
  for (Eigen::Index f = 0; f < out.mesh.faces.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const std::uint64_t a = std::uint32_t(out.mesh.faces(f, k)), b = std::uint32_t(out.mesh.faces(f, (k + 1) % 3));
      ++uses[(std::min(a, b) << 32) | std::max(a, b)];
    }
  for (const auto& [edge, count] : uses) {
    out.open_edges += count % 2;
    out.nonmanifold_edges += count > 2 && count % 2 == 0;
  }
  return out;
}

}  // namespace vc3d::tools::nerf
