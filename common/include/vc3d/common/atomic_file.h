#pragma once
// Atomic file output: a file is either absent, its old version, or complete, never half-written.

#include <filesystem>
#include <functional>
#include <string_view>

namespace vc3d {

/// Writes `path` atomically: calls `write(tmp)` with a temporary path in the same folder (same
/// extension, so format-by-extension writers such as OpenCV's work), then renames it onto `path`.
/// The parent folder is created when missing. If `write` throws, or leaves no file at `tmp`, the
/// temporary is removed and the exception (or a std::runtime_error) propagates; `path` is untouched.
void write_atomically(const std::filesystem::path& path,
                      const std::function<void(const std::filesystem::path& tmp)>& write);

/// Writes `contents` to `path` atomically (binary mode, exact bytes).
/// Throws std::runtime_error naming the path when the file cannot be written.
void write_text_atomically(const std::filesystem::path& path, std::string_view contents);

}  // namespace vc3d
