#pragma once
// Atomic file output: a file is either absent, its old version, or complete, never half-written.

#include <filesystem>
#include <functional>
#include <string_view>

namespace vc3d {

/// Writes `path` atomically and durably: calls `write(tmp)` with a temporary path in the same
/// folder (same extension, so format-by-extension writers such as OpenCV's work), flushes the
/// temporary to disk (fsync), renames it onto `path`, then flushes the folder, so that after a
/// power cut `path` holds either its old contents or the new ones, never an empty file.
/// The parent folder is created when missing. If `write` throws, or leaves no file at `tmp`, the
/// temporary is removed and the exception (or a std::runtime_error) propagates; `path` is untouched.
void write_atomically(const std::filesystem::path& path,
                      const std::function<void(const std::filesystem::path& tmp)>& write);

/// fsync of one file; throws std::runtime_error naming it when the flush fails.
void sync_file(const std::filesystem::path& path);

/// fsync of a folder (its entries: names created, renamed or removed); throws
/// std::runtime_error naming it when the flush fails (file systems that cannot flush folders
/// are accepted).
void sync_folder(const std::filesystem::path& folder);

/// Writes `contents` to `path` atomically (binary mode, exact bytes).
/// Throws std::runtime_error naming the path when the file cannot be written.
void write_text_atomically(const std::filesystem::path& path, std::string_view contents);

}  // namespace vc3d
