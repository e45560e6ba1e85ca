#pragma once
// Structural and CRC-32 check of a zip archive (PyTorch's checkpoint container) before libtorch
// reads it: libtorch 1.13's reader verifies no CRC-32 and parses damaged TorchScript code records,
// which can crash the process (tests/fuzz/regressions/README.md).

#include <cstdint>
#include <filesystem>

namespace vc3d {

/// Checks that `path` is a whole, undamaged zip archive, reading it once in 64 KiB chunks (no
/// allocation follows a size read from the file). Checked: the end-of-central-directory record
/// (searched in the last 64 KiB + 22 bytes, its comment ending at the end of the file) and, when
/// present, the ZIP64 locator and record (PyTorch always writes them), the 32-bit fields agreeing
/// with the ZIP64 ones; the central directory inside the file, before the end records, holding
/// exactly its recorded number of entries; for every entry, ZIP64 extra fields where its sizes or
/// offset are saturated, no encryption, no patched data (flag bit 5), method 0 (stored, compressed
/// size == uncompressed size) or 8 (deflate, what libtorch writes for TorchScript code), a local
/// header with its signature, the central entry's name and method, the data inside the file before
/// the central directory and overlapping no other entry's, a deflate stream that ends exactly at
/// its compressed size and inflates to exactly its uncompressed size, and the data's CRC-32 (zlib's
/// crc32) equal to the recorded one.
/// Not checked: what the records mean (pickles, TorchScript code), data descriptors, comments,
/// duplicate names. A crafted archive with correct CRC-32s passes.
/// @param path  the archive (a .pt checkpoint or weights file)
/// @throws vc3d::InputError naming `path` and the problem, e.g. "<path>: record 'archive/data/2'
///   fails its CRC-32 check (the file is damaged)", when the file is missing, unreadable, empty,
///   not a zip archive, truncated or damaged.
void check_zip_archive(const std::filesystem::path& path);

/// check_zip_archive, then what libtorch's archive reader demands once it has opened the zip: at
/// least one record; the first record in a folder ("archive/..."); a record "<folder>/.data/version"
/// or else "<folder>/version" (names compared without case, as the reader finds them) holding, after
/// leading white space, a decimal format version in [min_version, max_version]. libtorch 1.13
/// throws from its reader's constructor for each of these after it has allocated the zip state,
/// which is then never freed (found by the checkpoint fuzz target, tests/fuzz/regressions).
/// @param min_version, max_version  the versions the reader accepts (libtorch's
///   caffe2::serialize::kMinSupportedFileFormatVersion and kMaxSupportedFileFormatVersion)
/// @throws vc3d::InputError naming `path` and the problem, e.g. "<path>: a zip archive with no
///   records; expected a PyTorch archive (...)", or any of check_zip_archive's.
void check_torch_archive(const std::filesystem::path& path, std::uint64_t min_version, std::uint64_t max_version);

}  // namespace vc3d
