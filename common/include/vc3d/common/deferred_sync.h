#pragma once
// Deferring the flushes of write_atomically() (vc3d/common/atomic_file.h) for a batch of files.

#include <filesystem>

namespace vc3d {

/// While one is alive, write_atomically() (in any thread of the process) skips its two fsyncs;
/// the destructor flushes the file system holding `folder` once (syncfs). For many small files
/// that can be made again (a generated data set) whose completion a last, durable write marks
/// (vc3d-cubes, 10 cubes x 16 views, 640 files: 18.6 s with a flush per file, 4.7 s with one).
class DeferredSync {
 public:
  explicit DeferredSync(std::filesystem::path folder);
  ~DeferredSync();
  DeferredSync(const DeferredSync&) = delete;
  DeferredSync& operator=(const DeferredSync&) = delete;

 private:
  std::filesystem::path folder_;
};

}  // namespace vc3d
