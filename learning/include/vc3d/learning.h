#pragma once
// vc3d::learning: point-set distances as libtorch ops, the cube dataset and single image to
// point cloud, data-parallel training. Umbrella header; docs/learning.md has the overview.
#include "vc3d/learning/chamfer_distance.h"
#include "vc3d/learning/f_score.h"
#include "vc3d/learning/hausdorff_distance.h"
#include "vc3d/learning/nearest_neighbors.h"
#include "vc3d/learning/cube_dataset.h"
#include "vc3d/learning/image_to_points.h"
#include "vc3d/learning/points_training.h"
#include "vc3d/learning/points_memory.h"
#include "vc3d/learning/data_parallel.h"
#include "vc3d/learning/local_launch.h"
