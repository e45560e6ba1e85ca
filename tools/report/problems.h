#pragma once
// The three course problems as report sections: each declares its deliverables, its comparison
// table, its charts and 3D views from the runs it owns. Internal to vc3d-report.

#include <vector>

#include "report_page.h"

namespace vc3d::report {

/// Runs of one section, at most one per kind and identity (a later or full run replaces an
/// earlier or quick one), in discovery order.
using Runs = std::vector<const Run*>;

void problem1(Page& page, const Runs& runs);  // volume rendering and the lego NeRF
void problem2(Page& page, const Runs& runs);  // single image to point cloud
void problem3(Page& page, const Runs& runs);  // surface reconstruction

/// The identity of a run within its section: runs with equal identity compete for one slot.
std::string slot_of(const Run& run);

}  // namespace vc3d::report
