#pragma once
// vc3d-reconstruct across processes: MPI when vc3d was built with it (VC3D_WITH_MPI) and the tool
// runs under mpirun; a single process otherwise. MPI stays inside distributed.cpp.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "vc3d/geometry/reconstruct.h"

namespace vc3d::tools::surface {

/// What each process did, gathered on rank 0.
struct RankReport {
  std::int64_t bricks = 0;      ///< bricks of its share that held part of the narrow band
  double seconds = 0;           ///< wall time of its share (read, constraints, MLS, meshing)
  std::int64_t peak_rss = 0;    ///< bytes
  std::int64_t points_read = 0; ///< input points it read from the file (1/ranks with slabs)
  std::int64_t points_kept = 0; ///< input points it held (its slab and halo; all without slabs)
  std::int64_t first_layer = 0, end_layer = 0;  ///< its brick layers along the slab axis
};

/// The world this process belongs to (initialises MPI when launched by mpirun).
struct World {
  int rank = 0;
  int size = 1;
};
World join_world(int& argc, char**& argv);
void leave_world();
/// Ends every process with `code` after a failure on one of them (no rank left waiting).
[[noreturn]] void abort_world(int code);

/// Reconstructs `input` with the bricks shared over the world's processes and returns, on rank 0,
/// the welded reconstruction (equal to one process's) and every rank's report; other ranks
/// return an empty reconstruction. `resume` (one process only; null under MPI): stop and resume
/// the brick loop (geometry::BrickResume).
geometry::Reconstruction reconstruct_shared(const World& world, const std::filesystem::path& input,
                                            const geometry::ReconstructOptions& options,
                                            const geometry::ReconstructProgress& progress,
                                            std::vector<RankReport>& reports,
                                            geometry::BrickResume* resume = nullptr);

}  // namespace vc3d::tools::surface
