#pragma once
// Image files: PNG through OpenCV, animated GIF through giflib. Every write is atomic.

#include <filesystem>
#include <vector>

#include <torch/types.h>

namespace vc3d::rendering {

/// Reads a PNG (or any format OpenCV reads) as float32 (H, W, C) in [0, 1], channels in RGB(A)
/// order: C = 3 for colour, 4 when the file has alpha, 1 for grey; 8- and 16-bit files.
/// Throws std::runtime_error naming the path when the file is missing or unreadable.
torch::Tensor read_image(const std::filesystem::path& path);

/// Writes `image` (H, W), (H, W, 1), (H, W, 3) or (H, W, 4), RGB(A) order, any floating dtype,
/// values clamped to [0, 1] and rounded to 8 bits, as a PNG at `path` (atomically).
/// Throws std::invalid_argument for a bad shape, std::runtime_error when writing fails.
void write_png(const std::filesystem::path& path, const torch::Tensor& image);

/// Options of write_gif().
struct GifOptions {
  int delay_cs = 10;   // delay between frames in 1/100 s, >= 1 (10: 10 frames per second)
  int loop_count = 0;  // NETSCAPE loop count, 0 = forever, >= 0
};

/// Writes an animated GIF of `frames`, each (H, W, 3) RGB in [0, 1] of one common size, with
/// giflib (the encoder): every frame gets its own palette of at most 256 colours by median cut
/// (Heckbert 1982) at 8-bit precision; images of at most 256 colours are stored exactly. Atomic. Throws std::invalid_argument for no frames, mismatched or bad
/// shapes, or bad options; std::runtime_error when giflib fails.
void write_gif(const std::filesystem::path& path, const std::vector<torch::Tensor>& frames,
               const GifOptions& options = {});

/// Reads every frame of a GIF as float32 (H, W, 3) RGB in [0, 1] (giflib; for tests and
/// comparisons). Throws std::runtime_error naming the path on failure.
std::vector<torch::Tensor> read_gif(const std::filesystem::path& path);

}  // namespace vc3d::rendering
