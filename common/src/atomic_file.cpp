#include "vc3d/common/atomic_file.h"
#include "vc3d/common/deferred_sync.h"

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>

#include <fcntl.h>
#include <unistd.h>

namespace vc3d {
namespace {

std::filesystem::path temporary_beside(const std::filesystem::path& path) {
  static std::atomic<unsigned> counter{0};
  const std::string name = "." + path.stem().string() + ".tmp" + std::to_string(::getpid()) + "-" +
                           std::to_string(counter++) + path.extension().string();
  return path.parent_path() / name;
}

// fsync of a file or folder by path; throws std::runtime_error naming it when it fails.
void sync_path(const std::filesystem::path& path, bool folder) {
  const int fd = ::open(path.c_str(), folder ? (O_RDONLY | O_DIRECTORY) : O_RDONLY);
  if (fd < 0) {
    throw std::runtime_error("cannot open '" + path.string() + "' to flush it: " + std::strerror(errno));
  }
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  // Some file systems cannot fsync a folder (EINVAL); the rename is then as durable as they allow.
  if (rc != 0 && !(folder && (err == EINVAL || err == EROFS))) {
    throw std::runtime_error("cannot flush '" + path.string() + "' to disk: " + std::strerror(err));
  }
}

std::atomic<int> g_deferred{0};

}  // namespace

DeferredSync::DeferredSync(std::filesystem::path folder) : folder_(std::move(folder)) { ++g_deferred; }

DeferredSync::~DeferredSync() {
  --g_deferred;
  const int fd = ::open(folder_.empty() ? "." : folder_.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    ::syncfs(fd);
    ::close(fd);
  } else {
    ::sync();
  }
}

void sync_file(const std::filesystem::path& path) { sync_path(path, false); }

void sync_folder(const std::filesystem::path& folder) {
  sync_path(folder.empty() ? std::filesystem::path(".") : folder, true);
}

void write_atomically(const std::filesystem::path& path,
                      const std::function<void(const std::filesystem::path& tmp)>& write) {
  namespace fs = std::filesystem;
  if (path.empty() || path.filename().empty()) {
    throw std::invalid_argument("write_atomically: path '" + path.string() + "' names no file");
  }
  if (!path.parent_path().empty()) {
    std::error_code ec;
    fs::create_directories(path.parent_path(), ec);
    if (ec) {
      throw std::runtime_error("cannot create folder '" + path.parent_path().string() +
                               "': " + ec.message());
    }
  }
  const fs::path tmp = temporary_beside(path);
  try {
    write(tmp);
    if (!fs::exists(tmp)) {
      throw std::runtime_error("writing '" + path.string() + "' produced no file");
    }
    if (g_deferred.load() == 0) sync_file(tmp);  // the bytes reach the disk before the name does
    fs::rename(tmp, path);
  } catch (...) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw;
  }
  if (g_deferred.load() == 0) sync_folder(path.parent_path());  // the rename reaches the disk
}

void write_text_atomically(const std::filesystem::path& path, std::string_view contents) {
  write_atomically(path, [&](const std::filesystem::path& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot open '" + tmp.string() + "' for writing");
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.flush();
    if (!out) throw std::runtime_error("failed writing '" + path.string() + "' (disk full?)");
  });
}

}  // namespace vc3d
