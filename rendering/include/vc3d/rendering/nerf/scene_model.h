#pragma once
// What a capture's scene is modelled in (docs/nerf.md, "Scene models"), chosen from the capture:
// - box: the field, the occupancy grid and the marching live in one box of the field's frame
//   (sampler.aabb), rays marched from min_depth to max_depth inside it; an object capture whose
//   poses were normalised to the box (the Blender lego, COLMAP object captures);
// - ndc: forward-facing captures (LLFF's), rays mapped to normalised device coordinates
//   (ndc_rays.h), the field and the grid over the NDC cube, t in [0, 1): the frustum from the
//   near plane to infinity, resolved in image space and disparity, nothing outside it;
// - unbounded: 360-degree captures of scenes (a room, an object on a table in a room): the
//   normalised foreground box |x|_inf <= 1 kept as it is and the rest of space contracted into
//   [-2, 2]^3 (contract_points, mip-NeRF 360's), where the field and the occupancy grid live;
//   rays marched to max_depth with steps growing as cone_angle * t, so what lies beyond the
//   foreground is modelled at a resolution falling with its distance.
// "auto": ndc for a forward-facing capture whose near bound is known (LLFF); box for the Blender
// layout (synthetic renders on a plain background) and for an instant-ngp capture of aabb_scale 1
// (its scene ends at the unit cube); unbounded for any other capture.
#include <optional>
#include <string>

#include "vc3d/rendering/nerf/capture_dataset.h"
#include "vc3d/rendering/nerf/fields.h"
#include "vc3d/rendering/nerf/nerf_renderer.h"
#include "vc3d/rendering/nerf/occupancy_grid.h"

namespace vc3d::rendering::nerf {

/// The scene models above.
enum class SceneModel { box, ndc, unbounded, automatic };

/// "box", "ndc", "unbounded" or "auto". Throws std::invalid_argument listing them.
SceneModel parse_scene_model(const std::string& name);
/// The name parse_scene_model reads.
std::string to_string(SceneModel model);

/// `requested` with automatic resolved for the training split `train`.
SceneModel choose_scene_model(SceneModel requested, const CaptureSplit& train);

/// Sets up `model` (not automatic) for the training split `train`: for unbounded the sampler's
/// contraction, the contracted cube [-2, 2]^3 as the marching, field and grid box, max_depth at
/// least 1000 (the foreground's half side is 1) and cone_angle at least 1/256; for ndc the
/// sampler's NDC space (fit_ndc_space on the training cameras, the first view's focal lengths,
/// near plane 0.75 x the split's near bound), the marching box and the grid field's and
/// occupancy grid's box (the NDC cube, x and y widened by 25% for the views beside the average
/// one), depths [0, 1]; box leaves the options as they are. Throws std::invalid_argument for ndc
/// without a near bound (train.near == 0).
void apply_scene_model(SceneModel model, const CaptureSplit& train, NerfSamplerOptions& sampler,
                       FieldOptions& field, OccupancyGridOptions* grid);

}  // namespace vc3d::rendering::nerf
