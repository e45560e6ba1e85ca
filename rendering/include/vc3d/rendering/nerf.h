#pragma once
// vc3d's NeRF: everything under vc3d/rendering/nerf/. See docs/nerf.md.

#include "vc3d/rendering/nerf/blender_dataset.h"
#include "vc3d/rendering/nerf/capture_dataset.h"
#include "vc3d/rendering/nerf/colmap_model.h"
#include "vc3d/rendering/nerf/fields.h"
#include "vc3d/rendering/nerf/grid_encoding.h"
#include "vc3d/rendering/nerf/harmonic_embedding.h"
#include "vc3d/rendering/nerf/inverse_cdf.h"
#include "vc3d/rendering/nerf/memory_estimate.h"
#include "vc3d/rendering/nerf/nerf_renderer.h"
#include "vc3d/rendering/nerf/occupancy_grid.h"
#include "vc3d/rendering/nerf/packed_compositing.h"
#include "vc3d/rendering/nerf/ray_marching.h"
#include "vc3d/rendering/nerf/scene_transform.h"
#include "vc3d/rendering/nerf/trainer.h"
#include "vc3d/rendering/nerf/training_loop.h"
