#pragma once
// Helpers shared by the libFuzzer targets: each target writes its input to a file in a private
// temporary folder and calls vc3d's public reader on it. A documented exception (the reader's
// "bad input" types) is the expected outcome for most inputs; anything else (a crash, a sanitizer
// report, an undocumented exception escaping, a hang) is a finding.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

namespace vc3d::fuzz {

/// A folder unique to this process, created on first use and kept for the process's lifetime.
inline const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("vc3d_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

/// Writes `size` bytes to `path` (truncating).
inline void write_bytes(const std::filesystem::path& path, const std::uint8_t* data, std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
}

}  // namespace vc3d::fuzz
