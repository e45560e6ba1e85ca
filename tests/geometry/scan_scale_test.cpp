// Scan-scale reconstruction: bricks against one grid, the streamed PLY reader against the whole
// file reader, per-cell representatives, dense constraints, inward normals, noisy scans.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <condition_variable>
#include <mutex>
#include <random>
#include <thread>

#include <boost/test/unit_test.hpp>

#include "test_util.h"
#include "vc3d/geometry/mesh_quality.h"
#include "vc3d/geometry/ply_io.h"
#include "vc3d/geometry/point_bins.h"
#include "vc3d/geometry/reconstruct.h"

using namespace vc3d::geometry;
namespace fs = std::filesystem;

namespace {

PointCloud bunny() {
  return read_ply_points(fs::path(VC3D_DATA_DIR) / "bunny/bunny_3dvc_hw2_normals.ply");
}

// Vertices sorted lexicographically (meshes that agree up to vertex order compare equal).
Points sorted_vertices(const TriangleMesh& mesh) {
  std::vector<Eigen::Index> order(std::size_t(mesh.vertices.rows()));
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = Eigen::Index(i);
  std::sort(order.begin(), order.end(), [&](Eigen::Index a, Eigen::Index b) {
    for (int k = 0; k < 3; ++k)
      if (mesh.vertices(a, k) != mesh.vertices(b, k)) return mesh.vertices(a, k) < mesh.vertices(b, k);
    return false;
  });
  Points out(mesh.vertices.rows(), 3);
  for (std::size_t i = 0; i < order.size(); ++i) out.row(Eigen::Index(i)) = mesh.vertices.row(order[i]);
  return out;
}

// Largest coordinate difference of two meshes' sorted vertices (infinity when counts differ).
double vertex_difference(const TriangleMesh& a, const TriangleMesh& b) {
  if (a.vertices.rows() != b.vertices.rows()) return std::numeric_limits<double>::infinity();
  return (sorted_vertices(a) - sorted_vertices(b)).cwiseAbs().maxCoeff();
}

}  // namespace

BOOST_AUTO_TEST_SUITE(scan_scale)

BOOST_AUTO_TEST_CASE(bricks_equal_one_grid_on_a_closed_sphere) {
  const PointCloud cloud = test::sample_sphere(6000, 1.0, Eigen::Vector3d(0.1, 0.2, -0.1), 70);
  ReconstructOptions o;
  o.resolution = 64;
  o.brick_cells = 4096;  // one brick
  const Reconstruction one = reconstruct(cloud, o);
  BOOST_TEST(one.bricks == 1);
  BOOST_TEST(count_boundary_edges(one.mesh) == 0);
  for (int cells : {16, 23, 32}) {  // dividing the 64 cells, not dividing them, two bricks a side
    o.brick_cells = cells;
    const Reconstruction bricked = reconstruct(cloud, o);
    BOOST_TEST(bricked.bricks > 1, "brick " << cells);
    BOOST_TEST(bricked.mesh.faces.rows() == one.mesh.faces.rows(), "brick " << cells);
    BOOST_TEST(vertex_difference(bricked.mesh, one.mesh) <= 1e-9 * one.grid.voxel_size, "brick " << cells);
    BOOST_TEST(count_boundary_edges(bricked.mesh) == 0, "brick " << cells);
  }
}

BOOST_AUTO_TEST_CASE(bricks_equal_one_grid_on_the_open_bunny) {
  // The bunny's scan has holes, which the defaults leave open: the seams must still weld (no
  // boundary edge more than the one-grid mesh has).
  const PointCloud cloud = bunny();
  ReconstructOptions o;
  o.resolution = 96;
  o.brick_cells = 4096;
  const Reconstruction one = reconstruct(cloud, o);
  o.brick_cells = 23;
  const Reconstruction bricked = reconstruct(cloud, o);
  BOOST_TEST(bricked.bricks > 1);
  BOOST_TEST(bricked.mesh.faces.rows() == one.mesh.faces.rows());
  BOOST_TEST(count_boundary_edges(bricked.mesh) == count_boundary_edges(one.mesh));
  BOOST_TEST(vertex_difference(bricked.mesh, one.mesh) <= 1e-9 * one.grid.voxel_size);
}

BOOST_AUTO_TEST_CASE(streamed_ply_equals_the_whole_file_reader) {
  const fs::path dir = test::temp_dir("stream");
  PointCloud cloud = bunny();
  cloud.colours = (cloud.points.rowwise() - cloud.points.colwise().minCoeff()).cwiseAbs() * 5.0;
  cloud.colours = cloud.colours.cwiseMin(1.0);
  struct Form {
    const char* name;
    bool binary, float32;
  } forms[] = {{"double.ply", true, false}, {"float.ply", true, true}, {"ascii.ply", false, false}};
  for (const Form& f : forms) {
    PlyWriteOptions w;
    w.binary = f.binary;
    w.float32 = f.float32;
    write_ply_points(dir / f.name, cloud, w);
    const PointCloud whole = read_ply_points(dir / f.name);
    PlyPointStream stream(dir / f.name);
    BOOST_TEST(stream.size() == cloud.points.rows(), f.name);
    BOOST_TEST(stream.streamed() == f.binary, f.name);
    BOOST_TEST(stream.has_normals());
    BOOST_TEST(stream.has_colours());
    PointCloud got;
    got.points.resize(stream.size(), 3);
    got.normals.resize(stream.size(), 3);
    got.colours.resize(stream.size(), 3);
    Eigen::Index at = 0;
    for (PointCloud chunk = stream.read(1000); chunk.points.rows() > 0; chunk = stream.read(1000)) {
      got.points.middleRows(at, chunk.points.rows()) = chunk.points;
      got.normals.middleRows(at, chunk.points.rows()) = chunk.normals;
      got.colours.middleRows(at, chunk.points.rows()) = chunk.colours;
      at += chunk.points.rows();
    }
    BOOST_TEST(at == stream.size());
    BOOST_TEST((got.points - whole.points).cwiseAbs().maxCoeff() == 0.0, f.name);
    BOOST_TEST((got.normals - whole.normals).cwiseAbs().maxCoeff() == 0.0, f.name);
    BOOST_TEST((got.colours - whole.colours).cwiseAbs().maxCoeff() == 0.0, f.name);
    stream.seek(100);
    BOOST_TEST((stream.read(5).points - whole.points.middleRows(100, 5)).cwiseAbs().maxCoeff() == 0.0);
    BOOST_CHECK_THROW(stream.seek(-1), std::out_of_range);
  }
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(streamed_ply_refuses_bad_files_before_reading) {
  const fs::path dir = test::temp_dir("stream_bad");
  const PointCloud cloud = test::sample_sphere(200, 1.0, Eigen::Vector3d::Zero(), 71);
  write_ply_points(dir / "good.ply", cloud, {true, false});  // double: 48 bytes a vertex
  std::ifstream in(dir / "good.ply", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ofstream(dir / "truncated.ply", std::ios::binary) << bytes.substr(0, bytes.size() - 100);
  std::string huge = bytes;
  huge.replace(huge.find("element vertex 200"), 18, "element vertex 900000000000");
  std::ofstream(dir / "huge.ply", std::ios::binary) << huge;
  BOOST_CHECK_THROW(PlyPointStream(dir / "truncated.ply"), std::runtime_error);
  BOOST_CHECK_THROW(PlyPointStream(dir / "huge.ply"), std::runtime_error);
  // A NaN in the 7th vertex fails when its chunk is read, naming the vertex.
  {
    // write_ply_points refuses non-finite clouds: patch the bytes of a finite file instead.
    std::string patched = bytes;
    const std::size_t body = patched.find("end_header\n") + 11;
    const double q = std::nan("");
    std::memcpy(&patched[body + 7 * 48 + 8], &q, 8);
    std::ofstream(dir / "nan.ply", std::ios::binary) << patched;
  }
  PlyPointStream stream(dir / "nan.ply");
  try {
    stream.read(1000);
    BOOST_FAIL("a NaN was read");
  } catch (const std::invalid_argument& e) {
    BOOST_TEST(std::string(e.what()).find("vertex row 7:") != std::string::npos, e.what());
  }
  BOOST_CHECK_THROW(reconstruct_file(dir / "nan.ply"), std::invalid_argument);
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(fuzz_regression_list_property_in_vertex_element) {
  // Found by tests/fuzz (fuzz_ply): a misspelt element line leaves a list property on the vertex
  // element, on which PCL's reader aborted the process. vc3d's own decoder reads lists anywhere:
  // here the list's length runs past the end of the file, one "truncated" error.
  const fs::path file = fs::path(VC3D_SOURCE_DIR) / "tests/fuzz/regressions/ply_pcl_list_assert.ply";
  BOOST_REQUIRE(fs::exists(file));
  try {
    read_ply_points(file);
    BOOST_ERROR("expected std::runtime_error");
  } catch (const std::runtime_error& e) {
    BOOST_TEST(std::string(e.what()).find("truncated") != std::string::npos, e.what());
  }
  BOOST_CHECK_THROW(read_ply_mesh(file), std::runtime_error);
  BOOST_CHECK_THROW(PlyPointStream{file}, std::runtime_error);
}

BOOST_AUTO_TEST_CASE(file_reconstruction_equals_in_memory) {
  const fs::path dir = test::temp_dir("file_recon");
  // Dense enough at resolution 48 for the representatives to be used.
  const PointCloud cloud = test::sample_sphere(60000, 1.0, Eigen::Vector3d(0.2, 0, 0), 72);
  write_ply_points(dir / "sphere.ply", cloud);
  ReconstructOptions o;
  o.resolution = 48;
  o.brick_cells = 20;
  const Reconstruction memory = reconstruct(read_ply_points(dir / "sphere.ply"), o);
  const Reconstruction file = reconstruct_file(dir / "sphere.ply", o);
  BOOST_TEST(memory.binned);
  BOOST_TEST(file.binned);
  BOOST_TEST(memory.mls_points == file.mls_points);
  BOOST_TEST(memory.mls_points < 60000 / 2);
  BOOST_TEST(file.mesh.faces.rows() == memory.mesh.faces.rows());
  BOOST_TEST(vertex_difference(file.mesh, memory.mesh) == 0.0);
  // Representatives stay on the sphere to a fraction of a voxel.
  double worst = 0;
  for (Eigen::Index v = 0; v < file.mesh.vertices.rows(); ++v)
    worst = std::max(worst, std::abs((file.mesh.vertices.row(v) - Eigen::RowVector3d(0.2, 0, 0)).norm() - 1.0));
  BOOST_TEST(worst < 0.3 * file.grid.voxel_size, "worst " << worst);
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(stopped_brick_loop_resumes_to_the_same_mesh) {
  // Stop the brick loop after k evaluated bricks (as a signal would), pass the finished bricks
  // back, and the resumed run's mesh and counts equal an uninterrupted run's exactly, whether
  // it stops before the first brick, in the middle, or twice in a row.
  const fs::path dir = test::temp_dir("brick_resume");
  write_ply_points(dir / "sphere.ply", test::sample_sphere(4000, 1.0, Eigen::Vector3d(0.1, -0.2, 0), 81));
  ReconstructOptions o;
  o.resolution = 40;
  o.brick_cells = 8;
  const Reconstruction whole = reconstruct_file(dir / "sphere.ply", o);
  BOOST_TEST_REQUIRE(whole.bricks > 20);
  for (const std::vector<int>& stops : {std::vector<int>{0}, {7}, {3, 11}}) {
    BrickResume resume;
    for (const int k : stops) {
      int polls = 0;
      resume.stop = [&] { return polls++ == k; };
      const Reconstruction part = reconstruct_file(dir / "sphere.ply", o, {}, &resume);
      BOOST_TEST_REQUIRE(resume.stopped);
      BOOST_TEST(part.mesh.faces.rows() == 0);
      BOOST_TEST(std::is_sorted(resume.finished.begin(), resume.finished.end(),
                                [](const FinishedBrick& a, const FinishedBrick& b) { return a.brick < b.brick; }));
    }
    BOOST_TEST(resume.finished.size() == std::size_t(stops.size() == 1 ? stops[0] : stops[0] + stops[1]));
    resume.stop = {};
    const Reconstruction done = reconstruct_file(dir / "sphere.ply", o, {}, &resume);
    BOOST_TEST(!resume.stopped);
    BOOST_TEST(resume.finished.empty());
    BOOST_TEST((done.mesh.vertices == whole.mesh.vertices), "stops " << stops.size() << " first " << stops[0]);
    BOOST_TEST((done.mesh.faces == whole.mesh.faces));
    BOOST_TEST(done.bricks == whole.bricks);
    BOOST_TEST(done.mls_stats.active_blocks == whole.mls_stats.active_blocks);
    BOOST_TEST(done.mls_stats.total_blocks == whole.mls_stats.total_blocks);
    BOOST_TEST(done.mls_stats.evaluated_vertices == whole.mls_stats.evaluated_vertices);
    BOOST_TEST(done.mls_stats.outside_vertices == whole.mls_stats.outside_vertices);
  }
  // Finished bricks of another grid, or one brick twice, are refused.
  BrickResume bad;
  bad.finished.resize(1);
  bad.finished[0].brick = 1 << 20;
  BOOST_CHECK_THROW(reconstruct_file(dir / "sphere.ply", o, {}, &bad), std::invalid_argument);
  bad.finished.assign(2, FinishedBrick{});
  BOOST_CHECK_THROW(reconstruct_file(dir / "sphere.ply", o, {}, &bad), std::invalid_argument);
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(bins_do_not_depend_on_chunks) {
  const PointCloud cloud = test::sample_sphere(5000, 1.0, Eigen::Vector3d::Zero(), 73);
  const Eigen::Vector3d origin = Eigen::Vector3d::Constant(-1.5);
  PointBins whole(origin, 0.1), pieces(origin, 0.1);
  whole.add(cloud);
  for (Eigen::Index at = 0; at < 5000; at += 777) {
    const Eigen::Index n = std::min<Eigen::Index>(777, 5000 - at);
    PointCloud chunk;
    chunk.points = cloud.points.middleRows(at, n);
    chunk.normals = cloud.normals.middleRows(at, n);
    pieces.add(chunk);
  }
  const BinnedCloud a = whole.representatives(), b = pieces.representatives();
  BOOST_TEST(a.cloud.points.rows() == b.cloud.points.rows());
  BOOST_TEST((a.cloud.points - b.cloud.points).cwiseAbs().maxCoeff() == 0.0);
  BOOST_TEST((a.cloud.normals - b.cloud.normals).cwiseAbs().maxCoeff() == 0.0);
  BOOST_TEST(a.input_points == 5000);
  // Nor on the order of the points: reversed, the same representatives bit for bit.
  PointBins reversed(origin, 0.1);
  PointCloud backwards;
  backwards.points = cloud.points.colwise().reverse();
  backwards.normals = cloud.normals.colwise().reverse();
  reversed.add(backwards);
  const BinnedCloud c = reversed.representatives();
  BOOST_TEST((c.cloud.points == a.cloud.points));
  BOOST_TEST((c.cloud.normals == a.cloud.normals));
  BOOST_TEST((c.counts == a.counts));
  // Against the obvious reference: mean of the points whose floor((x - origin) / cell) match.
  std::int64_t total = 0;
  for (Eigen::Index r = 0; r < a.cloud.points.rows(); ++r) {
    const std::uint64_t key = cell_key(a.cloud.points.row(r).transpose(), origin, 0.1);
    Eigen::RowVector3d sum = Eigen::RowVector3d::Zero();
    int count = 0;
    for (Eigen::Index i = 0; i < 5000; ++i)
      if (cell_key(cloud.points.row(i).transpose(), origin, 0.1) == key) {
        sum += cloud.points.row(i);
        ++count;
      }
    BOOST_TEST_REQUIRE(count == a.counts[std::size_t(r)]);
    // Fixed-point means: within 2^-32 of a cell per axis of the exact mean.
    BOOST_TEST_REQUIRE((sum / count - a.cloud.points.row(r)).norm() < std::ldexp(0.1, -31));
    BOOST_TEST_REQUIRE(std::abs(a.cloud.normals.row(r).norm() - 1.0) < 1e-12);
    total += count;
  }
  BOOST_TEST(total == 5000);
  // Opposite normals in one cell cancel: that cell is dropped and counted.
  PointCloud pair;
  pair.points = Points(2, 3);
  pair.points << 0.01, 0.01, 0.01, 0.02, 0.02, 0.02;
  pair.normals = Points(2, 3);
  pair.normals << 0, 0, 1, 0, 0, -1;
  PointBins cancel(Eigen::Vector3d::Zero(), 1.0);
  cancel.add(pair);
  BOOST_TEST(cancel.representatives().dropped_normals == 1);
  BOOST_CHECK_THROW(PointBins(origin, 0.0), std::invalid_argument);
  PointCloud far;
  far.points = Points::Constant(1, 3, -10.0);
  BOOST_CHECK_THROW(whole.add(far), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(dense_constraints_keep_each_offset_nearest_to_its_point) {
  // 200k points on two concentric spheres 0.01 apart (spacing ~0.006, eps0 = 0.035): every eps
  // between them shrinks; check the rule by brute force on a seeded sample of points.
  PointCloud cloud = test::sample_sphere(200000, 1.0, Eigen::Vector3d::Zero(), 74);
  cloud.points.bottomRows(100000) *= 1.01;
  const OffsetConstraints c = make_offset_constraints(cloud);
  const Eigen::Index n = cloud.points.rows();
  BOOST_TEST(c.epsilon.maxCoeff() < 0.6 * c.initial_epsilon);  // every eps halved at least once
  std::mt19937 rng(75);
  std::uniform_int_distribution<Eigen::Index> pick(0, n - 1);
  for (int t = 0; t < 40; ++t) {
    const Eigen::Index i = pick(rng);
    for (const Eigen::Index row : {n + i, 2 * n + i}) {
      const Eigen::RowVector3d q = c.points.row(row);
      const double own = (q - cloud.points.row(i)).squaredNorm();
      const double best = (cloud.points.rowwise() - q).rowwise().squaredNorm().minCoeff();
      BOOST_TEST_REQUIRE(best >= own * (1 - 1e-12));
    }
    // Maximal: the doubled eps fails on one side (unless eps is eps0).
    const double eps = c.epsilon(i);
    if (eps < c.initial_epsilon) {
      bool fails = false;
      for (double side : {1.0, -1.0}) {
        const Eigen::RowVector3d q = cloud.points.row(i) + side * 2 * eps * cloud.normals.row(i);
        const double own = (q - cloud.points.row(i)).squaredNorm();
        fails = fails || (cloud.points.rowwise() - q).rowwise().squaredNorm().minCoeff() < own * (1 - 1e-12);
      }
      BOOST_TEST_REQUIRE(fails);
    }
  }
}

BOOST_AUTO_TEST_CASE(inward_normals_are_flipped) {
  PointCloud cloud = test::sample_sphere(4000, 1.0, Eigen::Vector3d::Zero(), 76);
  ReconstructOptions o;
  o.resolution = 32;
  const Reconstruction out = reconstruct(cloud, o);
  cloud.normals = -cloud.normals;
  const Reconstruction in = reconstruct(cloud, o);
  BOOST_TEST(!out.normals_flipped);
  BOOST_TEST(in.normals_flipped);
  BOOST_TEST(mesh_signed_volume(in.mesh) > 0);
  BOOST_TEST(vertex_difference(in.mesh, out.mesh) == 0.0);
  o.flip_inward_normals = false;
  BOOST_TEST(mesh_signed_volume(reconstruct(cloud, o).mesh) < 0);
}

BOOST_AUTO_TEST_CASE(noisy_scan_with_outliers) {
  // The sphere with Gaussian noise of 0.1% of the diagonal, jittered normals and 1% outliers
  // in the bounding box. Outliers far from the surface are dropped (no blobs); those within the
  // support of the surface remain and bump it by up to a few voxels (3.6 measured).
  PointCloud cloud = test::sample_sphere(40000, 1.0, Eigen::Vector3d::Zero(), 77);
  std::mt19937 rng(78);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  const double sigma = 0.001 * std::sqrt(12.0);
  for (Eigen::Index i = 0; i < cloud.points.rows(); ++i) {
    if (i % 100 == 0) {
      cloud.points.row(i) << u(rng), u(rng), u(rng);
    } else {
      for (int k = 0; k < 3; ++k) cloud.points(i, k) += sigma * g(rng);
    }
    Eigen::RowVector3d n = cloud.normals.row(i) + 0.1 * Eigen::RowVector3d(g(rng), g(rng), g(rng));
    cloud.normals.row(i) = n.normalized();
  }
  ReconstructOptions o;
  o.resolution = 64;
  const Reconstruction r = reconstruct(cloud, o);
  Eigen::Index far = 0;
  double worst = 0;
  for (Eigen::Index v = 0; v < r.mesh.vertices.rows(); ++v) {
    far += std::abs(r.mesh.vertices.row(v).norm() - 1.0) > r.grid.voxel_size;
    worst = std::max(worst, std::abs(r.mesh.vertices.row(v).norm() - 1.0));
  }
  BOOST_TEST(r.mesh.faces.rows() > 5000);
  BOOST_TEST(r.outliers > 300);  // of 400, the others lie within the support of the sphere
  BOOST_TEST(r.outliers < 400);
  BOOST_TEST(double(far) < 0.06 * double(r.mesh.vertices.rows()), far << " vertices farther than a voxel");
  BOOST_TEST(worst < 4 * r.grid.voxel_size);
}

namespace {

// MPI_Alltoallv between threads standing for processes: each of `count` callers deposits one
// buffer per receiver; every caller leaves with what the others sent it, in sender order. The
// k-th call of every thread forms round k.
class ThreadExchange {
 public:
  explicit ThreadExchange(int count) : count_(count), calls_(std::size_t(count), 0) {}
  std::vector<char> operator()(int me, const std::vector<std::vector<char>>& outgoing) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (int(outgoing.size()) != count_) throw std::logic_error("ThreadExchange: one buffer per process expected");
    Round& round = rounds_[calls_[std::size_t(me)]++];
    round.sent.resize(std::size_t(count_));
    round.sent[std::size_t(me)] = outgoing;
    if (++round.deposited == count_) done_.notify_all();
    done_.wait(lock, [&] { return round.deposited == count_; });
    std::vector<char> received;
    for (const auto& from : round.sent) received.insert(received.end(), from[std::size_t(me)].begin(), from[std::size_t(me)].end());
    if (++round.taken == count_) rounds_.erase(calls_[std::size_t(me)] - 1);
    return received;
  }
  // MPI_Allreduce over the exchange: everyone sends its values to everyone, each reduces.
  template <typename T, typename Reduce>
  void all_reduce(int me, std::vector<T>& values, Reduce reduce) {
    const char* bytes = reinterpret_cast<const char*>(values.data());
    const std::vector<char> mine(bytes, bytes + values.size() * sizeof(T));
    const std::vector<char> all = (*this)(me, std::vector<std::vector<char>>(std::size_t(count_), mine));
    std::vector<T> from(values.size());
    for (int q = 0; q < count_; ++q) {
      std::memcpy(from.data(), all.data() + std::size_t(q) * mine.size(), mine.size());
      for (std::size_t i = 0; i < values.size(); ++i) values[i] = q == 0 ? from[i] : reduce(values[i], from[i]);
    }
  }

 private:
  struct Round {
    std::vector<std::vector<std::vector<char>>> sent;  // [sender][receiver]
    int deposited = 0, taken = 0;
  };
  int count_;
  std::vector<long> calls_;
  std::map<long, Round> rounds_;
  std::mutex mutex_;
  std::condition_variable done_;
};

// reconstruct_file_share on `count` threads standing for processes, their parts welded in brick
// order, against reconstruct_file of the same file. `slabs`: the file is cut into slabs (else
// every process reads it whole and takes bricks b % count, as for noisy input).
void check_slabs_equal_one_process(const fs::path& file, const ReconstructOptions& o, int count, bool binned,
                                   bool slabs = true) {
  const Reconstruction one = reconstruct_file(file, o);
  BOOST_TEST(one.binned == binned);
  ThreadExchange world(count);
  std::vector<BrickShare> shares(static_cast<std::size_t>(count));
  std::vector<Reconstruction> results(static_cast<std::size_t>(count));
  std::vector<std::string> errors(static_cast<std::size_t>(count));
  std::vector<std::thread> threads;
  for (int q = 0; q < count; ++q) {
    shares[std::size_t(q)].index = q;
    shares[std::size_t(q)].count = count;
    BrickShare& share = shares[std::size_t(q)];
    share.sum_over_processes = [&world, q](std::vector<std::int64_t>& v) {
      world.all_reduce(q, v, [](std::int64_t a, std::int64_t b) { return a + b; });
    };
    share.min_over_processes = [&world, q](std::vector<double>& v) {
      world.all_reduce(q, v, [](double a, double b) { return std::min(a, b); });
    };
    share.exchange = [&world, q](const std::vector<std::vector<char>>& out) { return world(q, out); };
    threads.emplace_back([&, q] {
      try {
        results[std::size_t(q)] = reconstruct_file_share(file, o, &shares[std::size_t(q)]);
      } catch (const std::exception& e) {
        errors[std::size_t(q)] = e.what();
      }
    });
  }
  for (auto& t : threads) t.join();
  std::vector<std::pair<std::int64_t, GridMesh>> parts;
  std::int64_t kept = 0, read = 0;
  for (int q = 0; q < count; ++q) {
    BOOST_TEST_REQUIRE(errors[std::size_t(q)].empty(), errors[std::size_t(q)]);
    const BrickShare& s = shares[std::size_t(q)];
    BOOST_TEST(s.slab == slabs);
    kept += s.points_kept;
    read += s.points_read;
    // Each process read its 1/count of the file, not the whole file.
    if (slabs) BOOST_TEST(s.points_read <= one.input_points / count + 1);
    // Every process counts the whole input: the sums, not its own part.
    BOOST_TEST(results[std::size_t(q)].mls_points == one.mls_points);
    BOOST_TEST(results[std::size_t(q)].outliers == one.outliers);
    BOOST_TEST(results[std::size_t(q)].normals_flipped == one.normals_flipped);
    for (std::size_t k = 0; k < s.parts.size(); ++k) parts.emplace_back(s.part_bricks[k], s.parts[k]);
  }
  if (slabs) {
    BOOST_TEST(shares.front().first_layer == 0);
    for (int q = 1; q < count; ++q) BOOST_TEST(shares[std::size_t(q)].first_layer == shares[std::size_t(q) - 1].end_layer);
    // Each process held its slab and the halo, not the whole input.
    for (const BrickShare& s : shares) BOOST_TEST(s.points_kept < one.input_points, s.points_kept << " points kept");
    BOOST_TEST(kept >= one.input_points);
    BOOST_TEST(read == one.input_points);
  }
  std::sort(parts.begin(), parts.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<GridMesh> ordered;
  for (auto& [brick, part] : parts) ordered.push_back(std::move(part));
  const TriangleMesh welded = weld(ordered);
  BOOST_TEST(welded.faces.rows() == one.mesh.faces.rows());
  BOOST_TEST((welded.faces == one.mesh.faces));
  BOOST_TEST((welded.vertices == one.mesh.vertices));
}

}  // namespace

BOOST_AUTO_TEST_CASE(slabs_over_processes_equal_one_process_dense_and_sparse) {
  const fs::path dir = test::temp_dir("slabs");
  // Dense (binned at resolution 64) and flipped inwards, so the normal vote is summed too.
  PointCloud sphere = test::sample_sphere(80000, 1.0, Eigen::Vector3d(0.1, 0, 0), 90);
  sphere.normals = -sphere.normals;
  write_ply_points(dir / "sphere.ply", sphere, {true, false});
  ReconstructOptions o;
  o.resolution = 64;
  o.brick_cells = 12;
  check_slabs_equal_one_process(dir / "sphere.ply", o, 3, /*binned=*/true);
  // The course bunny: sparser than the grid at resolution 160 (raw points), open.
  write_ply_points(dir / "bunny.ply", bunny(), {true, false});
  o.resolution = 160;
  o.brick_cells = 24;
  check_slabs_equal_one_process(dir / "bunny.ply", o, 2, /*binned=*/false);
  fs::remove_all(dir);
}

// A sphere with Gaussian noise of 0.015 along each axis (0.43% of the diagonal, 0.65 voxels at
// resolution 96): the noise is estimated, averaged before binning, and the surface lands
// closer than without; files, memory and processes agree.
PointCloud noisy_sphere(double sigma, unsigned seed) {
  PointCloud cloud = test::sample_sphere(120000, 1.0, Eigen::Vector3d(0.1, 0, 0), seed);
  std::mt19937 rng(seed + 1);
  std::normal_distribution<double> g(0.0, sigma);
  for (Eigen::Index i = 0; i < cloud.points.rows(); ++i) cloud.points.row(i) += Eigen::RowVector3d(g(rng), g(rng), g(rng));
  return cloud;
}

double mean_radial_error(const TriangleMesh& mesh) {
  double sum = 0;
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v)
    sum += std::abs((mesh.vertices.row(v) - Eigen::RowVector3d(0.1, 0, 0)).norm() - 1.0);
  return sum / double(std::max<Eigen::Index>(1, mesh.vertices.rows()));
}

BOOST_AUTO_TEST_CASE(noise_is_estimated_and_averaged) {
  const double sigma = 0.015;
  const PointCloud cloud = noisy_sphere(sigma, 95);
  ReconstructOptions o;
  o.resolution = 96;
  const Reconstruction adapted = reconstruct(cloud, o);
  BOOST_TEST(adapted.noise_adapted);
  BOOST_TEST(std::abs(adapted.noise / sigma - 1.0) < 0.15, "estimated " << adapted.noise);
  o.adapt_to_noise = false;
  const Reconstruction plain = reconstruct(cloud, o);
  BOOST_TEST(!plain.noise_adapted);
  const double e_adapted = mean_radial_error(adapted.mesh), e_plain = mean_radial_error(plain.mesh);
  // Measured: 0.16 sigma averaged, 0.77 sigma without (the plain fit keeps most of the noise).
  BOOST_TEST(e_adapted < 0.3 * sigma, e_adapted);
  BOOST_TEST(e_adapted < 0.5 * e_plain, e_adapted << " against " << e_plain);
  // Closed but for a few trimmed triangles (10 boundary edges measured, of about 60,000).
  BOOST_TEST(count_boundary_edges(adapted.mesh) < 40);
  // Stray points just off the surface (6 sigma out, inside the support but beyond the averaging
  // window's reach) are dropped as outliers rather than bumping the fit.
  PointCloud stray = cloud;
  for (Eigen::Index i = 0; i < stray.points.rows(); i += 200) {
    const Eigen::RowVector3d c(0.1, 0, 0);
    const Eigen::RowVector3d d = (stray.points.row(i) - c).normalized();
    stray.points.row(i) = c + (1.0 + 6 * sigma) * d;
  }
  o.adapt_to_noise = true;
  const Reconstruction strayed = reconstruct(stray, o);
  BOOST_TEST(strayed.outliers >= 500, strayed.outliers);  // 600 placed
  BOOST_TEST(mean_radial_error(strayed.mesh) < 0.3 * sigma);
  // The clean sphere: nothing estimated worth averaging, the mesh as without the estimate.
  const PointCloud clean = noisy_sphere(0.0, 95);
  o.adapt_to_noise = true;
  const Reconstruction a = reconstruct(clean, o);
  o.adapt_to_noise = false;
  const Reconstruction b = reconstruct(clean, o);
  BOOST_TEST(!a.noise_adapted);
  BOOST_TEST(a.noise < 0.05 * a.grid.voxel_size, a.noise);
  BOOST_TEST((a.mesh.faces == b.mesh.faces));
  BOOST_TEST((a.mesh.vertices == b.mesh.vertices));
}

BOOST_AUTO_TEST_CASE(noisy_file_memory_and_processes_agree) {
  const fs::path dir = test::temp_dir("noisy");
  write_ply_points(dir / "sphere.ply", noisy_sphere(0.015, 96), {true, false});
  ReconstructOptions o;
  o.resolution = 96;
  o.brick_cells = 24;
  const Reconstruction file = reconstruct_file(dir / "sphere.ply", o);
  const Reconstruction memory = reconstruct(read_ply_points(dir / "sphere.ply"), o);
  BOOST_TEST(file.noise_adapted);
  BOOST_TEST(file.noise == memory.noise);
  BOOST_TEST((file.mesh.faces == memory.mesh.faces));
  BOOST_TEST((file.mesh.vertices == memory.mesh.vertices));
  check_slabs_equal_one_process(dir / "sphere.ply", o, 2, /*binned=*/true, /*slabs=*/false);
  fs::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(split_layers_balances_point_counts) {
  BOOST_TEST((split_layers({5, 5, 5, 5}, 2) == std::vector<std::int64_t>{0, 2, 4}));
  BOOST_TEST((split_layers({10, 0, 0, 10}, 2) == std::vector<std::int64_t>{0, 1, 4}));
  BOOST_TEST((split_layers({1, 1, 1, 1, 1, 1}, 3) == std::vector<std::int64_t>{0, 2, 4, 6}));
  // More processes than occupied layers: empty runs, boundaries never decrease.
  const std::vector<std::int64_t> cut = split_layers({0, 7, 0}, 4);
  BOOST_TEST(cut.front() == 0);
  BOOST_TEST(cut.back() == 3);
  BOOST_TEST(std::is_sorted(cut.begin(), cut.end()));
  BOOST_TEST((split_layers({3, 4}, 1) == std::vector<std::int64_t>{0, 2}));
  BOOST_CHECK_THROW(split_layers({1}, 0), std::invalid_argument);
  BOOST_CHECK_THROW(split_layers({1, -1}, 2), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(bad_brick_and_bin_options) {
  const PointCloud cloud = test::sample_sphere(500, 1.0, Eigen::Vector3d::Zero(), 79);
  ReconstructOptions o;
  o.brick_cells = 2;
  BOOST_CHECK_THROW(reconstruct(cloud, o), std::invalid_argument);
  o = ReconstructOptions{};
  o.bin_voxels = -1;
  BOOST_CHECK_THROW(reconstruct(cloud, o), std::invalid_argument);
  o = ReconstructOptions{};
  o.bin_min_points = 0.5;
  BOOST_CHECK_THROW(reconstruct(cloud, o), std::invalid_argument);
  o = ReconstructOptions{};
  o.halo_voxels = -1;
  BOOST_CHECK_THROW(reconstruct(cloud, o), std::invalid_argument);
}

BOOST_AUTO_TEST_SUITE_END()
