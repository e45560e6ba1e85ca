#pragma once
// The checkpoint of an interrupted vc3d-reconstruct: the finished bricks of its MLS loop
// (geometry::FinishedBrick: keyed part, narrow-band flag and counts) and a description of the
// input and options that made them, so that --resume refuses a checkpoint of another run.
//
// Format (binary, little-endian as written by this machine): the line
// "vc3d reconstruct checkpoint 1\n"; the description (u64 length, bytes); u64 brick count; per
// brick: i64 index, i64 active, i64 active_blocks, total_blocks, evaluated_vertices,
// outside_vertices, i64 vertex count V, i64 face count F, V x 3 f64 vertices, V u64 edge keys,
// F x 3 i32 faces; last, the u64 FNV-1a hash of every byte before it.

#include <filesystem>
#include <string>
#include <vector>

#include "vc3d/geometry/reconstruct.h"

namespace vc3d::tools::surface {

/// Writes `bricks` with `description` to `path` atomically (complete or absent).
/// Throws std::runtime_error naming the path when it cannot be written.
void write_brick_checkpoint(const std::filesystem::path& path, const std::string& description,
                            const std::vector<geometry::FinishedBrick>& bricks);

/// Reads the bricks of a checkpoint written by write_brick_checkpoint with the same
/// `description`. Throws vc3d::InputError naming the path for a file that is missing, not such a
/// checkpoint or damaged (hash or sizes), and for one written with another description (the
/// message names the first line that differs).
std::vector<geometry::FinishedBrick> read_brick_checkpoint(const std::filesystem::path& path,
                                                           const std::string& description);

}  // namespace vc3d::tools::surface
