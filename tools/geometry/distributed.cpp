// The bricks of one reconstruction shared over MPI ranks: every rank reads 1/size of the input and
// sends each point to the ranks whose slab of brick layers plus halo holds it
// (geometry::reconstruct_file_share; global sums by MPI_Allreduce, points by MPI_Alltoallv),
// meshes its slab's bricks, and rank 0 gathers the edge-keyed parts and welds them in brick
// order, so the mesh equals one process's bit for bit.
#include "distributed.h"

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <numeric>
#include <stdexcept>

#ifdef VC3D_WITH_MPI
#include <mpi.h>
#endif

namespace vc3d::tools::surface {
namespace {

std::int64_t peak_rss() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return std::int64_t(usage.ru_maxrss) * 1024;
}

#ifdef VC3D_WITH_MPI
bool mpi_started = false;

template <typename T>
void put(std::vector<char>& out, const T* data, std::size_t count) {
  const char* bytes = reinterpret_cast<const char*>(data);
  out.insert(out.end(), bytes, bytes + count * sizeof(T));
}

template <typename T>
const char* take(const char* in, T* data, std::size_t count) {
  std::memcpy(data, in, count * sizeof(T));
  return in + count * sizeof(T);
}

// One rank's parts as bytes: per part its brick, vertex and face counts, vertices, keys, faces.
std::vector<char> pack(const geometry::BrickShare& share) {
  std::vector<char> out;
  for (std::size_t p = 0; p < share.parts.size(); ++p) {
    const geometry::GridMesh& part = share.parts[p];
    const std::int64_t head[3] = {share.part_bricks[p], part.mesh.vertices.rows(), part.mesh.faces.rows()};
    put(out, head, 3);
    put(out, part.mesh.vertices.data(), std::size_t(part.mesh.vertices.size()));
    put(out, part.keys.data(), part.keys.size());
    put(out, part.mesh.faces.data(), std::size_t(part.mesh.faces.size()));
  }
  return out;
}

// MPI_Alltoallv of byte buffers: outgoing[q] to rank q; what every rank sent here, in rank order.
std::vector<char> exchange(const std::vector<std::vector<char>>& outgoing) {
  const int size = int(outgoing.size());
  const std::size_t ranks = outgoing.size();
  std::vector<int> send_counts(ranks), send_offsets(ranks), receive_counts(ranks), receive_offsets(ranks);
  std::int64_t sent = 0;
  for (int q = 0; q < size; ++q) {
    send_offsets[std::size_t(q)] = int(sent);
    send_counts[std::size_t(q)] = int(outgoing[std::size_t(q)].size());
    sent += std::int64_t(outgoing[std::size_t(q)].size());
  }
  if (sent > std::numeric_limits<int>::max())
    throw std::runtime_error("exchange: " + std::to_string(sent) + " bytes in one round; expected under 2 GiB");
  std::vector<char> send;
  send.reserve(std::size_t(sent));
  for (const std::vector<char>& part : outgoing) send.insert(send.end(), part.begin(), part.end());
  MPI_Alltoall(send_counts.data(), 1, MPI_INT, receive_counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
  std::int64_t received = 0;
  for (int q = 0; q < size; ++q) {
    receive_offsets[std::size_t(q)] = int(received);
    received += receive_counts[std::size_t(q)];
  }
  if (received > std::numeric_limits<int>::max())
    throw std::runtime_error("exchange: " + std::to_string(received) + " bytes in one round; expected under 2 GiB");
  std::vector<char> receive(static_cast<std::size_t>(received));
  MPI_Alltoallv(send.data(), send_counts.data(), send_offsets.data(), MPI_BYTE, receive.data(), receive_counts.data(),
                receive_offsets.data(), MPI_BYTE, MPI_COMM_WORLD);
  return receive;
}

void unpack(const char* in, const char* end, std::vector<std::pair<std::int64_t, geometry::GridMesh>>& parts) {
  while (in < end) {
    std::int64_t head[3];
    in = take(in, head, 3);
    geometry::GridMesh part;
    part.mesh.vertices.resize(head[1], 3);
    part.keys.resize(std::size_t(head[1]));
    part.mesh.faces.resize(head[2], 3);
    in = take(in, part.mesh.vertices.data(), std::size_t(part.mesh.vertices.size()));
    in = take(in, part.keys.data(), part.keys.size());
    in = take(in, part.mesh.faces.data(), std::size_t(part.mesh.faces.size()));
    parts.emplace_back(head[0], std::move(part));
  }
}
#endif

}  // namespace

World join_world(int& argc, char**& argv) {
  World world;
#ifdef VC3D_WITH_MPI
  // Only under a launcher: a plain run needs no MPI runtime at all.
  if (std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMI_SIZE") || std::getenv("PMIX_RANK")) {
    MPI_Init(&argc, &argv);
    mpi_started = true;
    MPI_Comm_rank(MPI_COMM_WORLD, &world.rank);
    MPI_Comm_size(MPI_COMM_WORLD, &world.size);
  }
#else
  (void)argc;
  (void)argv;
#endif
  return world;
}

void leave_world() {
#ifdef VC3D_WITH_MPI
  if (mpi_started) MPI_Finalize();
  mpi_started = false;
#endif
}

void abort_world(int code) {
#ifdef VC3D_WITH_MPI
  if (mpi_started) MPI_Abort(MPI_COMM_WORLD, code);
#endif
  std::exit(code);
}

geometry::Reconstruction reconstruct_shared(const World& world, const std::filesystem::path& input,
                                            const geometry::ReconstructOptions& options,
                                            const geometry::ReconstructProgress& progress,
                                            std::vector<RankReport>& reports, geometry::BrickResume* resume) {
  const auto start = std::chrono::steady_clock::now();
  if (world.size == 1) {
    geometry::Reconstruction r = geometry::reconstruct_file(input, options, progress, resume);
    reports = {{r.bricks, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), peak_rss(),
                r.input_points, r.input_points, 0, 0}};
    return r;
  }
  if (resume) throw std::logic_error("reconstruct_shared: a run over several processes does not resume");
#ifdef VC3D_WITH_MPI
  geometry::BrickShare share;
  share.index = world.rank;
  share.count = world.size;
  share.sum_over_processes = [](std::vector<std::int64_t>& values) {
    MPI_Allreduce(MPI_IN_PLACE, values.data(), int(values.size()), MPI_INT64_T, MPI_SUM, MPI_COMM_WORLD);
  };
  share.min_over_processes = [](std::vector<double>& values) {
    MPI_Allreduce(MPI_IN_PLACE, values.data(), int(values.size()), MPI_DOUBLE, MPI_MIN, MPI_COMM_WORLD);
  };
  share.exchange = exchange;
  geometry::Reconstruction r =
      geometry::reconstruct_file_share(input, options, &share, world.rank == 0 ? progress : geometry::ReconstructProgress{});
  // Per rank: bricks, seconds, peak memory, and its share of the narrow band's counts (summed on
  // rank 0, so metrics.json reports the whole band, not rank 0's part of it).
  constexpr int kFields = 10;
  const double mine[kFields] = {double(r.bricks),
                                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
                                double(peak_rss()),
                                double(r.mls_stats.active_blocks),
                                double(r.mls_stats.evaluated_vertices),
                                double(r.mls_stats.outside_vertices),
                                double(share.points_kept),
                                double(share.first_layer),
                                double(share.end_layer),
                                double(share.points_read)};
  std::vector<double> all(kFields * std::size_t(world.size));
  MPI_Gather(mine, kFields, MPI_DOUBLE, all.data(), kFields, MPI_DOUBLE, 0, MPI_COMM_WORLD);
  const std::vector<char> bytes = pack(share);
  if (bytes.size() > std::size_t(std::numeric_limits<int>::max()))
    throw std::runtime_error("rank " + std::to_string(world.rank) + " holds " + std::to_string(bytes.size()) +
                             " bytes of mesh; expected under 2 GiB per rank (use more ranks)");
  const int count = int(bytes.size());
  std::vector<int> counts(std::size_t(world.size)), offsets(std::size_t(world.size));
  MPI_Gather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::vector<char> gathered;
  if (world.rank == 0) {
    std::int64_t total = 0;
    for (int q = 0; q < world.size; ++q) {
      offsets[std::size_t(q)] = int(total);
      total += counts[std::size_t(q)];
    }
    if (total > std::numeric_limits<int>::max())
      throw std::runtime_error("the gathered mesh exceeds 2 GiB; expected less");
    gathered.resize(std::size_t(total));
  }
  MPI_Gatherv(bytes.data(), count, MPI_CHAR, gathered.data(), counts.data(), offsets.data(), MPI_CHAR, 0,
              MPI_COMM_WORLD);
  if (world.rank != 0) return geometry::Reconstruction{};
  std::vector<std::pair<std::int64_t, geometry::GridMesh>> parts;
  unpack(gathered.data(), gathered.data() + gathered.size(), parts);
  std::stable_sort(parts.begin(), parts.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<geometry::GridMesh> ordered;
  ordered.reserve(parts.size());
  for (auto& [brick, part] : parts) ordered.push_back(std::move(part));
  const auto weld_start = std::chrono::steady_clock::now();
  r.mesh = geometry::weld(ordered);
  const double weld_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - weld_start).count();
  r.stages.push_back({"weld", weld_s});
  r.total_seconds += weld_s;
  r.bricks = 0;
  r.mls_stats.active_blocks = r.mls_stats.evaluated_vertices = r.mls_stats.outside_vertices = 0;
  reports.clear();
  for (int q = 0; q < world.size; ++q) {
    const double* f = &all[std::size_t(kFields * q)];
    reports.push_back({std::int64_t(f[0]), f[1], std::int64_t(f[2]), std::int64_t(f[9]), std::int64_t(f[6]),
                       std::int64_t(f[7]), std::int64_t(f[8])});
    r.bricks += reports.back().bricks;
    r.mls_stats.active_blocks += std::int64_t(f[3]);
    r.mls_stats.evaluated_vertices += std::int64_t(f[4]);
    r.mls_stats.outside_vertices += std::int64_t(f[5]);
  }
  return r;
#else
  throw std::logic_error("reconstruct_shared: several processes without MPI");
#endif
}

}  // namespace vc3d::tools::surface
