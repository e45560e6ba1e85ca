#pragma once
// Umbrella header of vc3d::geometry.
#include "vc3d/geometry/types.h"
#include "vc3d/geometry/ply_io.h"
