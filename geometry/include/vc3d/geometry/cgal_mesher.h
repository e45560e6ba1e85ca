#pragma once
// CGAL's Delaunay-refinement surface mesher (Boissonnat and Oudot 2005, CGAL make_surface_mesh)
// on the same sampled implicit function marching cubes sees (trilinear interpolation of the grid).

#include "vc3d/geometry/grid.h"

namespace vc3d::geometry {

/// Options of cgal_mesh_implicit. Lengths are multiples of the grid's voxel size.
struct CgalMesherOptions {
  double angle_bound = 30.0;      // minimum facet angle (degrees)
  double radius_bound = 4.0;      // maximum surface Delaunay ball radius (voxels)
  double distance_bound = 0.15;   // maximum centre-to-centre distance (voxels): the adaptivity knob
  int initial_points = 60;        // initial surface points found by ray shooting
};

/// Meshes {x : f(x) = 0} of the trilinearly interpolated grid field. Facets are dense where the
/// surface curves and sparse where it is flat (the distance bound). The bounding sphere is centred
/// at the most negative evaluated vertex and encloses the whole grid. Faces are oriented outwards
/// (towards increasing f). Throws std::invalid_argument for bad options or a field without a
/// negative vertex; std::runtime_error when CGAL finds no surface.
TriangleMesh cgal_mesh_implicit(const SparseGrid& field, const CgalMesherOptions& options = {});

}  // namespace vc3d::geometry
