#pragma once
// Helpers the test suites share for files and the environment: a temporary folder, a whole text
// file, and VC3D_MEMORY_LIMIT_BYTES set for a scope.

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>

namespace vc3d::testing {

/// A fresh temporary folder <tmp>/<name>_<random>, removed with its contents at scope exit.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& name = "vc3d_test") {
    path = std::filesystem::temp_directory_path() /
           (name + "_" + std::to_string(std::random_device{}()));
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  /// Writes `bytes` to <path>/<name> (replacing it) and returns that path.
  std::filesystem::path write(const std::string& name, const std::string& bytes) const {
    const std::filesystem::path p = path / name;
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }
};

/// The whole file as text (empty when it cannot be opened).
inline std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/// Sets VC3D_MEMORY_LIMIT_BYTES (vc3d/common/memory_budget.h) to `bytes`, or unsets it for
/// nullptr, for the guard's scope, and restores what was there.
class MemoryLimit {
 public:
  explicit MemoryLimit(const char* bytes) {
    if (const char* old = std::getenv(kVariable)) old_ = old, had_ = true;
    if (bytes)
      ::setenv(kVariable, bytes, 1);
    else
      ::unsetenv(kVariable);
  }
  ~MemoryLimit() {
    if (had_)
      ::setenv(kVariable, old_.c_str(), 1);
    else
      ::unsetenv(kVariable);
  }
  MemoryLimit(const MemoryLimit&) = delete;
  MemoryLimit& operator=(const MemoryLimit&) = delete;

 private:
  static constexpr const char* kVariable = "VC3D_MEMORY_LIMIT_BYTES";
  std::string old_;
  bool had_ = false;
};

}  // namespace vc3d::testing
