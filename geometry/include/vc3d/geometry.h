#pragma once
// Umbrella header of vc3d::geometry.
#include "vc3d/geometry/types.h"
#include "vc3d/geometry/ply_io.h"
#include "vc3d/geometry/grid.h"
#include "vc3d/geometry/point_bins.h"
#include "vc3d/geometry/offset_constraints.h"
#include "vc3d/geometry/mls_implicit.h"
#include "vc3d/geometry/marching_cubes.h"
#include "vc3d/geometry/cgal_mesher.h"
#include "vc3d/geometry/normals.h"
#include "vc3d/geometry/reference_reconstruction.h"
#include "vc3d/geometry/mesh_quality.h"
#include "vc3d/geometry/reconstruct.h"
