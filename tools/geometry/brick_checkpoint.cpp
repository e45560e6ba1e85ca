#include "brick_checkpoint.h"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>

#include "vc3d/common/atomic_file.h"
#include "vc3d/common/input_error.h"

namespace vc3d::tools::surface {
namespace {

constexpr char kMagic[] = "vc3d reconstruct checkpoint 1\n";

std::uint64_t fnv1a(const char* data, std::size_t size) {
  std::uint64_t h = 14695981039346656037ull;
  for (std::size_t i = 0; i < size; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 1099511628211ull;
  }
  return h;
}

template <typename T>
void put(std::string& out, const T* data, std::size_t count) {
  out.append(reinterpret_cast<const char*>(data), count * sizeof(T));
}

template <typename T>
void put_one(std::string& out, T value) {
  put(out, &value, 1);
}

// Reads from a byte range, throwing when it runs out.
class Reader {
 public:
  Reader(const std::string& bytes, std::size_t end) : bytes_(bytes), end_(end) {}
  template <typename T>
  void take(T* data, std::size_t count) {
    const std::size_t size = count * sizeof(T);
    if (count > end_ || size > end_ - at_) throw std::runtime_error("it ends early");
    if (size == 0) return;  // an empty array's data() may be null, which memcpy must not get
    std::memcpy(data, bytes_.data() + at_, size);
    at_ += size;
  }
  template <typename T>
  T one() {
    T value{};
    take(&value, 1);
    return value;
  }
  bool done() const { return at_ == end_; }

 private:
  const std::string& bytes_;
  std::size_t end_, at_ = 0;
};

// The first line where two descriptions differ, "<this run's> vs <the checkpoint's>".
std::string first_difference(const std::string& mine, const std::string& theirs) {
  std::istringstream a(mine), b(theirs);
  std::string la, lb;
  while (true) {
    const bool ga = bool(std::getline(a, la)), gb = bool(std::getline(b, lb));
    if (!ga && !gb) return "?";
    if (!ga) la = "(nothing)";
    if (!gb) lb = "(nothing)";
    if (la != lb || !ga || !gb) return "this run has '" + la + "', the checkpoint '" + lb + "'";
  }
}

}  // namespace

void write_brick_checkpoint(const std::filesystem::path& path, const std::string& description,
                            const std::vector<geometry::FinishedBrick>& bricks) {
  std::string out(kMagic);
  put_one<std::uint64_t>(out, description.size());
  out += description;
  put_one<std::uint64_t>(out, bricks.size());
  for (const geometry::FinishedBrick& b : bricks) {
    const geometry::TriangleMesh& mesh = b.part.mesh;
    if (b.part.keys.size() != std::size_t(mesh.vertices.rows()))
      throw std::logic_error("write_brick_checkpoint: brick " + std::to_string(b.brick) + " has " +
                             std::to_string(b.part.keys.size()) + " keys for " +
                             std::to_string(mesh.vertices.rows()) + " vertices");
    const std::int64_t head[8] = {b.brick,
                                  b.active ? 1 : 0,
                                  b.stats.active_blocks,
                                  b.stats.total_blocks,
                                  b.stats.evaluated_vertices,
                                  b.stats.outside_vertices,
                                  std::int64_t(mesh.vertices.rows()),
                                  std::int64_t(mesh.faces.rows())};
    put(out, head, 8);
    put(out, mesh.vertices.data(), std::size_t(mesh.vertices.size()));
    put(out, b.part.keys.data(), b.part.keys.size());
    put(out, mesh.faces.data(), std::size_t(mesh.faces.size()));
  }
  put_one<std::uint64_t>(out, fnv1a(out.data(), out.size()));
  write_text_atomically(path, out);
}

std::vector<geometry::FinishedBrick> read_brick_checkpoint(const std::filesystem::path& path,
                                                           const std::string& description) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": checkpoint not found or unreadable");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t magic = sizeof kMagic - 1;
  if (bytes.compare(0, magic, kMagic) != 0)
    throw InputError(path.string() + ": not a vc3d-reconstruct checkpoint (expected '" +
                     std::string(kMagic, magic - 1) + "' first)");
  if (bytes.size() < magic + 8) throw InputError(path.string() + ": damaged checkpoint (it ends early)");
  std::uint64_t hash = 0;
  std::memcpy(&hash, bytes.data() + bytes.size() - 8, 8);
  if (hash != fnv1a(bytes.data(), bytes.size() - 8))
    throw InputError(path.string() + ": damaged checkpoint (its hash does not match its contents)");
  std::vector<geometry::FinishedBrick> bricks;
  std::string theirs;
  try {
    Reader r(bytes, bytes.size() - 8);
    std::string skip(magic, '\0');
    r.take(skip.data(), magic);
    theirs.resize(r.one<std::uint64_t>());
    r.take(theirs.data(), theirs.size());
    if (theirs != description) {
      throw InputError(path.string() + ": written by a run with another input or options (" +
                       first_difference(description, theirs) +
                       "); resume with the same command, or start again with --overwrite");
    }
    const std::uint64_t count = r.one<std::uint64_t>();
    for (std::uint64_t i = 0; i < count; ++i) {
      std::int64_t head[8];
      r.take(head, 8);
      if (head[0] < 0 || head[6] < 0 || head[7] < 0) throw std::runtime_error("negative counts");
      geometry::FinishedBrick b;
      b.brick = head[0];
      b.active = head[1] != 0;
      b.stats.active_blocks = head[2];
      b.stats.total_blocks = head[3];
      b.stats.evaluated_vertices = head[4];
      b.stats.outside_vertices = head[5];
      if (std::uint64_t(head[6]) > bytes.size() || std::uint64_t(head[7]) > bytes.size())
        throw std::runtime_error("counts beyond the file");
      b.part.mesh.vertices.resize(head[6], 3);
      b.part.keys.resize(std::size_t(head[6]));
      b.part.mesh.faces.resize(head[7], 3);
      r.take(b.part.mesh.vertices.data(), std::size_t(b.part.mesh.vertices.size()));
      r.take(b.part.keys.data(), b.part.keys.size());
      r.take(b.part.mesh.faces.data(), std::size_t(b.part.mesh.faces.size()));
      if (b.part.mesh.faces.size() > 0 &&
          (b.part.mesh.faces.minCoeff() < 0 || b.part.mesh.faces.maxCoeff() >= head[6]))
        throw std::runtime_error("a face index outside its brick's vertices");
      bricks.push_back(std::move(b));
    }
    if (!r.done()) throw std::runtime_error("bytes after the last brick");
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(path.string() + ": damaged checkpoint (" + e.what() + ")");
  }
  return bricks;
}

}  // namespace vc3d::tools::surface
