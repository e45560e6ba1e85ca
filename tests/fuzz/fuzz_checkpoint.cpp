// libFuzzer target: the NeRF checkpoint / weights loader (load_field_checkpoint) with a small
// grid field and occupancy grid. `-vc3d_write_seed=FILE` writes a valid checkpoint of that field
// (the seed corpus) and exits. Expected: the step count, or std::runtime_error (vc3d::InputError).
#include <cstring>
#include <iostream>
#include <stdexcept>

#include <torch/types.h>

#include "fuzz_common.h"
#include "vc3d/rendering/nerf/fields.h"
#include "vc3d/rendering/nerf/occupancy_grid.h"
#include "vc3d/rendering/nerf/trainer.h"

namespace rn = vc3d::rendering::nerf;

namespace {

rn::FieldOptions small_field() {
  rn::FieldOptions f;
  f.type = rn::FieldType::grid;
  f.grid.grid.n_levels = 2;
  f.grid.grid.log2_table_size = 6;
  f.grid.grid.base_resolution = 2;
  f.grid.grid.max_resolution = 4;
  f.grid.hidden_width = 8;
  f.grid.geo_features = 3;
  f.grid.sh_degree = 1;
  f.grid.color_layers = 1;
  return f;
}

rn::OccupancyGridOptions small_grid() {
  rn::OccupancyGridOptions o;
  o.resolution = 4;
  return o;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int* argc, char*** argv) {
  for (int i = 1; i < *argc; ++i) {
    const char* flag = "-vc3d_write_seed=";
    if (std::strncmp((*argv)[i], flag, std::strlen(flag)) == 0) {
      torch::manual_seed(0);
      auto field = rn::make_field(small_field());
      rn::OccupancyGrid grid(small_grid());
      rn::save_field_weights((*argv)[i] + std::strlen(flag), *field, &grid, 7);
      std::cerr << "wrote " << (*argv)[i] + std::strlen(flag) << "\n";
      std::exit(0);
    }
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static auto field = rn::make_field(small_field());
  static rn::OccupancyGrid grid(small_grid());
  const auto path = vc3d::fuzz::scratch() / "checkpoint.pt";
  vc3d::fuzz::write_bytes(path, data, size);
  try {
    (void)rn::load_field_checkpoint(path, *field, &grid);
  } catch (const std::runtime_error&) {
  }
  return 0;
}
