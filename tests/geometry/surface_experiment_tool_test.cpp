// vc3d-surface-experiment end to end on a small sphere: the run folder's rules (inputs checked
// before anything is written, no second run into a folder without --overwrite), and a SIGTERM
// that stops it after a finished run, with --resume giving the uninterrupted tables.
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <boost/test/unit_test.hpp>

#include "test_files.h"
#include "test_process.h"
#include "test_util.h"
#include "vc3d/geometry/point_io.h"

namespace fs = std::filesystem;
namespace vt = vc3d::testing;
using namespace vc3d::geometry;

namespace {

const std::string kTool = std::string(VC3D_BIN_DIR) + "/vc3d-surface-experiment";

int run(const std::string& command, const fs::path& log) {
  const int status = std::system((command + " > " + log.string() + " 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// A 3000-point sphere and its reference mesh (vc3d-reconstruct at a finer resolution).
struct Sphere {
  vt::TempDir dir{"vc3d_surface_experiment"};
  fs::path cloud = dir.path / "sphere.ply", reference = dir.path / "ref" / "mesh.ply";
  Sphere() {
    write_ply_points(cloud, test::sample_sphere(3000, 1.0, Eigen::Vector3d::Zero(), 61));
    const std::string make_ref = std::string(VC3D_BIN_DIR) + "/vc3d-reconstruct --input " + cloud.string() +
                                 " --resolution 40 --set images.size=64 --output-dir " + (dir.path / "ref").string();
    BOOST_TEST_REQUIRE(run(make_ref, dir.path / "ref.txt") == 0, vt::read_text(dir.path / "ref.txt"));
  }
  // The quick experiment (5 settings) at a small resolution, a few seconds on one thread.
  std::string command(const fs::path& out) const { return command(out, cloud, reference); }
  static std::string command(const fs::path& out, const fs::path& input, const fs::path& reference) {
    return kTool + " --quick --input " + input.string() + " --reference " + reference.string() +
           " --set resolution=24 --set metrics.samples=3000 --set images.size=64 --threads 1 --output-dir " +
           out.string();
  }
};

// `table` (table.csv, or table.md's rows) without its time column (the 8th), and without the
// CGAL Poisson row: that reference is not reproducible (two calls on the same points, in one
// process or two, differ by a few triangles on this sphere).
std::string without_time(const std::string& table, char separator) {
  std::istringstream lines(table);
  std::string line, kept;
  const int column = separator == '|' ? 8 : 7;  // a markdown row starts with its separator
  while (std::getline(lines, line)) {
    if (line.find("cgal-poisson") != std::string::npos) continue;
    std::vector<std::string> fields;
    std::string field;
    std::istringstream cells(line);
    while (std::getline(cells, field, separator)) fields.push_back(field);
    for (std::size_t i = 0; i < fields.size(); ++i)
      if (int(i) != column) kept += fields[i] + separator;
    kept += "\n";
  }
  return kept;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(surface_experiment_tool)

BOOST_AUTO_TEST_CASE(sigterm_stops_after_a_run_and_resume_gives_the_same_tables) {
  const Sphere sphere;
  const fs::path& dir = sphere.dir.path;
  BOOST_TEST_REQUIRE(run(sphere.command(dir / "a"), dir / "a.txt") == 0, vt::read_text(dir / "a.txt"));
  for (const char* f : {"table.md", "table.csv", "results.json", "answers.md", "side_by_side.png",
                        "speed_vs_error.png", "config.yaml", "runs/mls-d1/metrics.json"})
    BOOST_TEST(fs::exists(dir / "a" / f), f);

  // SIGTERM while the first setting runs: it finishes, and the experiment stops there.
  const fs::path b = dir / "b", log = dir / "b.txt";
  const pid_t pid = vt::spawn(sphere.command(b), log);
  BOOST_TEST_REQUIRE(pid > 0);
  BOOST_TEST_REQUIRE(vt::wait_for_text(log, "[1/6] mls-d0", pid, 60.0), vt::read_text(log));
  ::kill(pid, SIGTERM);
  const int code = vt::wait_exit(pid);
  const std::string text = vt::read_text(log);
  BOOST_TEST_REQUIRE(code == 143, text);
  // "interrupted by SIGTERM at run 1 of 6; checkpoint saved to <b>/runs; resume with: ... --resume"
  for (const std::string& part : {std::string("interrupted by SIGTERM at run "),
                                  " of 6; checkpoint saved to " + (b / "runs").string(),
                                  std::string("resume with: vc3d-surface-experiment"), std::string(" --resume")})
    BOOST_TEST(text.find(part) != std::string::npos, part << " in: " << text);
  BOOST_TEST(fs::exists(b / "runs/mls-d0/metrics.json"));
  BOOST_TEST(!fs::exists(b / "runs/pcl-greedy/metrics.json"));
  for (const char* f : {"table.md", "table.csv", "answers.md", ".vc3d.lock"}) BOOST_TEST(!fs::exists(b / f), f);

  // Without --resume the folder is refused; with other options --resume is (exit 2).
  BOOST_TEST(run(sphere.command(b), dir / "c.txt") == 2, vt::read_text(dir / "c.txt"));
  BOOST_TEST(run(sphere.command(b) + " --resume --set metrics.samples=2000", dir / "d.txt") == 2,
             vt::read_text(dir / "d.txt"));
  BOOST_TEST(vt::read_text(dir / "d.txt").find("another input or options") != std::string::npos,
             vt::read_text(dir / "d.txt"));

  // --resume reads the finished runs back, runs the others, and writes the uninterrupted tables.
  BOOST_TEST_REQUIRE(run(sphere.command(b) + " --resume", dir / "e.txt") == 0, vt::read_text(dir / "e.txt"));
  BOOST_TEST(vt::read_text(dir / "e.txt").find("mls-d0 (finished before, read back)") != std::string::npos,
             vt::read_text(dir / "e.txt"));
  BOOST_TEST(without_time(vt::read_text(b / "table.csv"), ',') ==
             without_time(vt::read_text(dir / "a/table.csv"), ','));
  BOOST_TEST(without_time(vt::read_text(b / "table.md"), '|') == without_time(vt::read_text(dir / "a/table.md"), '|'));
  BOOST_TEST(vt::read_text(b / "table.csv").find("\ncgal-poisson,") != std::string::npos);
  BOOST_TEST(fs::exists(b / "answers.md"));
  BOOST_TEST(fs::exists(b / "side_by_side.png"));
}

BOOST_AUTO_TEST_CASE(bad_input_writes_nothing_and_a_finished_run_is_kept) {
  const Sphere sphere;
  const fs::path& dir = sphere.dir.path;
  const fs::path truncated = sphere.dir.write("truncated.ply", vt::read_text(sphere.cloud).substr(0, 2000));
  const struct {
    fs::path input, reference;
    std::string set;
    const char* why;
  } cases[] = {
      {sphere.cloud, dir / "missing.ply", "", "missing reference"},
      {sphere.cloud, sphere.cloud, "", "reference without faces"},
      {truncated, sphere.reference, "", "truncated input"},
      {dir / "missing.ply", sphere.reference, "", "missing input"},
      {sphere.cloud, sphere.reference, " --set mls.wieght=gaussian", "typo key"},
      {sphere.cloud, sphere.reference, " --set images.size=8", "image size"},
      {sphere.cloud, sphere.reference, " --set mls.radius=-1", "negative radius"},
  };
  int n = 0;
  for (const auto& c : cases) {
    const fs::path out = dir / ("out" + std::to_string(n));
    const fs::path log = dir / ("log" + std::to_string(n++) + ".txt");
    BOOST_TEST(run(Sphere::command(out, c.input, c.reference) + c.set, log) == 2, c.why << ": " << vt::read_text(log));
    BOOST_TEST(!fs::exists(out), c.why);
  }
  BOOST_TEST_REQUIRE(run(sphere.command(dir / "done"), dir / "done.txt") == 0, vt::read_text(dir / "done.txt"));
  const std::string table = vt::read_text(dir / "done/table.md");
  const std::string again = sphere.command(dir / "done") + " --set resolution=16";
  BOOST_TEST(run(again, dir / "again.txt") == 2, vt::read_text(dir / "again.txt"));
  BOOST_TEST(vt::read_text(dir / "again.txt").find("--resume to continue it") != std::string::npos,
             vt::read_text(dir / "again.txt"));
  BOOST_TEST(vt::read_text(dir / "done/table.md") == table);
}

BOOST_AUTO_TEST_SUITE_END()
