#include "vc3d/rendering/nerf/scene_model.h"

#include <algorithm>
#include <stdexcept>

namespace vc3d::rendering::nerf {

SceneModel parse_scene_model(const std::string& name) {
  for (SceneModel m : {SceneModel::box, SceneModel::ndc, SceneModel::unbounded, SceneModel::automatic})
    if (name == to_string(m)) return m;
  throw std::invalid_argument("scene model '" + name + "', expected box, ndc, unbounded or auto");
}

std::string to_string(SceneModel model) {
  switch (model) {
    case SceneModel::box: return "box";
    case SceneModel::ndc: return "ndc";
    case SceneModel::unbounded: return "unbounded";
    case SceneModel::automatic: return "auto";
  }
  return "auto";
}

SceneModel choose_scene_model(SceneModel requested, const CaptureSplit& train) {
  if (requested != SceneModel::automatic) return requested;
  if (train.forward_facing && train.near > 0) return SceneModel::ndc;
  if (train.aabb_scale == 1) return SceneModel::box;  // instant-ngp: nothing beyond the unit cube
  return train.layout == CaptureLayout::blender ? SceneModel::box : SceneModel::unbounded;
}

void apply_scene_model(SceneModel model, const CaptureSplit& train, NerfSamplerOptions& sampler,
                       FieldOptions& field, OccupancyGridOptions* grid) {
  if (model == SceneModel::automatic)
    throw std::invalid_argument("apply_scene_model: resolve 'auto' first (choose_scene_model)");
  if (model == SceneModel::box) return;
  if (model == SceneModel::unbounded) {
    const std::array<double, 6> cube = {-2.0, -2.0, -2.0, 2.0, 2.0, 2.0};
    sampler.contract = true;
    sampler.cone_angle = std::max(sampler.cone_angle, 1.0 / 256);
    sampler.max_depth = std::max(sampler.max_depth, 1000.0);
    sampler.aabb = cube;
    field.grid.aabb = cube;
    if (grid) grid->aabb = cube;
    return;
  }
  if (!(train.near > 0))
    throw std::invalid_argument("apply_scene_model: the ndc scene model needs the capture's near bound "
                                "(LLFF's poses_bounds.npy); this " + to_string(train.layout) +
                                " capture has none: use the box model");
  const BlenderSplit& v = train.views;
  const PixelCamera& c = train.intrinsics.front();
  sampler.ndc = fit_ndc_space(v.camera_to_world, 2.0 * c.fx / c.width, 2.0 * c.fy / c.height, 0.75 * train.near);
  const std::array<double, 6> cube = {-1.25, -1.25, -1.0, 1.25, 1.25, 1.0};
  sampler.aabb = cube;
  sampler.min_depth = 0.0;
  sampler.max_depth = 1.0;
  field.grid.aabb = cube;
  if (grid) grid->aabb = cube;
}

}  // namespace vc3d::rendering::nerf
