#pragma once
// vc3d::rendering: cameras, rays, samplers, compositing, the volume renderer, SDF scenes, image IO
// and metrics, and NeRF (vc3d/rendering/nerf.h).

#include "vc3d/rendering/camera.h"
#include "vc3d/rendering/compositing.h"
#include "vc3d/rendering/field.h"
#include "vc3d/rendering/fit_views.h"
#include "vc3d/rendering/image_io.h"
#include "vc3d/rendering/image_metrics.h"
#include "vc3d/rendering/nerf.h"
#include "vc3d/rendering/point_splat.h"
#include "vc3d/rendering/rays.h"
#include "vc3d/rendering/sampler.h"
#include "vc3d/rendering/sdf_scene.h"
#include "vc3d/rendering/volume_renderer.h"
