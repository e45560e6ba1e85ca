// tool_main's exit codes, begin_run's folder rules (lock, --overwrite, nothing written before the
// run starts, error.txt after a failure), the plain-number range checks and the interrupt flag.
#include "tool_main.h"

#include <csignal>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <sys/wait.h>
#include <unistd.h>

#include <boost/test/unit_test.hpp>

#include "test_files.h"
#include "vc3d/common/atomic_file.h"
#include "vc3d/common/input_error.h"
#include "vc3d/common/interrupt.h"
#include "vc3d/version.h"

namespace fs = std::filesystem;
namespace vt = vc3d::tools;

using vc3d::testing::TempDir;

namespace {

std::size_t entries(const fs::path& dir) {
  return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

std::string read_all(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Runs a tool named "vc3d-test" with `args` in this process; `body` is its run().
int run_tool(const std::vector<std::string>& args, const std::function<int(vt::CommonOptions&)>& body) {
  CLI::App app{"vc3d-test"};
  vt::CommonOptions opts;
  vt::add_common_options(app, opts, /*config_required=*/false, /*output_required=*/false);
  std::vector<std::string> storage = {"/some/bin/vc3d-test"};
  storage.insert(storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& s : storage) argv.push_back(s.data());
  return vt::tool_main(app, static_cast<int>(argv.size()), argv.data(), [&] { return body(opts); });
}

int start_then(vt::CommonOptions& opts, const std::function<void()>& after) {
  vt::begin_run(opts, vt::load_config(opts, "a: 1\n"));
  after();
  return 0;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(tool_main)

BOOST_AUTO_TEST_CASE(exit_codes_follow_the_kind_of_failure) {
  TempDir dir{"vc3d_tool_main"};
  const std::string out = (dir.path / "out").string();
  // Bad input before the run starts: 2, and nothing is written.
  BOOST_TEST(run_tool({"--output-dir", out}, [](vt::CommonOptions&) -> int { throw vt::UsageError("bad"); }) == 2);
  BOOST_TEST(run_tool({"--output-dir", out}, [](vt::CommonOptions&) -> int { throw std::runtime_error("unreadable input"); }) == 2);
  BOOST_TEST(!fs::exists(out));
  // A runtime failure once the run has started: 1, one error.txt, no config.yaml or command.txt.
  BOOST_TEST(run_tool({"--output-dir", out}, [](vt::CommonOptions& o) {
               return start_then(o, [] { throw std::runtime_error("disk full"); });
             }) == 1);
  BOOST_TEST(entries(out) == 1u);
  BOOST_TEST(read_all(fs::path(out) / "error.txt") == "vc3d-test: disk full\n");
  // Bad input found after the start is still 2 (InputError, invalid_argument).
  BOOST_TEST(run_tool({"--output-dir", out}, [](vt::CommonOptions& o) {
               return start_then(o, [] { throw vc3d::InputError("x.ply: truncated"); });
             }) == 2);
  BOOST_TEST(entries(out) == 1u);  // the previous error.txt was replaced, not added to
  BOOST_TEST(read_all(fs::path(out) / "error.txt") == "vc3d-test: x.ply: truncated\n");
  BOOST_TEST(run_tool({"--output-dir", out}, [](vt::CommonOptions& o) {
               return start_then(o, [] { throw std::bad_alloc(); });
             }) == 1);
  BOOST_TEST(run_tool({"--output-dir", out}, [](vt::CommonOptions& o) {
               return start_then(o, [] { throw vc3d::Interrupted(SIGTERM, "stopped"); });
             }) == 143);
  BOOST_TEST(fs::exists(fs::path(out) / "config.yaml"));  // an interrupted run stays a (resumable) run
  BOOST_TEST(!fs::exists(fs::path(out) / ".vc3d.lock"));  // the lock is released on every path
  BOOST_TEST(run_tool({"--version"}, [](vt::CommonOptions&) { return 5; }) == 0);
  BOOST_TEST(run_tool({"--help"}, [](vt::CommonOptions&) { return 5; }) == 0);
  BOOST_TEST(std::string(VC3D_VERSION).find('.') != std::string::npos);
}

BOOST_AUTO_TEST_CASE(range_errors_use_plain_numbers) {
  CLI::App app{"t"};
  vt::CommonOptions opts;
  vt::add_common_options(app, opts, false, false);
  try {
    app.parse(std::vector<std::string>{"-3", "--threads"});  // CLI11 takes the vector reversed
    BOOST_FAIL("expected a validation error");
  } catch (const CLI::ParseError& e) {
    const std::string what = e.what();
    BOOST_TEST(what.find("expected an integer from 0 to 1024") != std::string::npos, what);
    BOOST_TEST(what.find("e+") == std::string::npos, what);
  }
  BOOST_TEST(vt::integer_range(1, 10)("0").find("from 1 to 10") != std::string::npos);
  BOOST_TEST(vt::integer_range(1, 10)("5").empty());
  BOOST_TEST(vt::integer_range(1, 10)("5x").find("not an integer") != std::string::npos);
  BOOST_TEST(vt::number_range(0, 2.5)("-1").find("from 0 to 2.5") != std::string::npos);
  BOOST_CHECK_THROW(vt::check_count("--num-cubes", -1, 1, 100), vt::UsageError);
}

BOOST_AUTO_TEST_CASE(existing_run_needs_overwrite_and_other_files_are_kept) {
  TempDir dir{"vc3d_tool_main"};
  const fs::path out = dir.path / "run";
  auto ok = [](vt::CommonOptions& o) { return start_then(o, [&] { vc3d::write_text_atomically(o.output_dir / "result.txt", "1"); }); };
  BOOST_TEST(run_tool({"--output-dir", out.string()}, ok) == 0);
  BOOST_TEST(fs::exists(out / "config.yaml"));
  BOOST_TEST(fs::exists(out / "command.txt"));
  BOOST_TEST(read_all(out / "command.txt") == "vc3d-test --output-dir " + out.string() + "\n");
  // A second run into it is refused and changes nothing.
  BOOST_TEST(run_tool({"--output-dir", out.string()}, ok) == 2);
  BOOST_TEST(entries(out) == 3u);
  // --overwrite replaces the run: the old files go.
  vc3d::write_text_atomically(out / "stale.txt", "old");
  BOOST_TEST(run_tool({"--output-dir", out.string(), "--overwrite"}, ok) == 0);
  BOOST_TEST(!fs::exists(out / "stale.txt"));
  BOOST_TEST(fs::exists(out / "result.txt"));
  // A folder of other files is never emptied, --overwrite or not.
  const fs::path mine = dir.path / "mine";
  vc3d::write_text_atomically(mine / "thesis.tex", "precious");
  BOOST_TEST(run_tool({"--output-dir", mine.string(), "--overwrite"}, ok) == 2);
  BOOST_TEST(read_all(mine / "thesis.tex") == "precious");
  BOOST_TEST(entries(mine) == 1u);
  // An empty folder is fine.
  fs::create_directories(dir.path / "empty");
  BOOST_TEST(run_tool({"--output-dir", (dir.path / "empty").string()}, ok) == 0);
}

BOOST_AUTO_TEST_CASE(lock_refuses_a_live_process_and_replaces_a_dead_ones) {
  TempDir dir{"vc3d_tool_main"};
  const fs::path out = dir.path / "run";
  fs::create_directories(out);
  auto ok = [](vt::CommonOptions& o) { return start_then(o, [] {}); };
  // A live process (our parent) holds the lock: refused, its PID named.
  std::ofstream(out / ".vc3d.lock") << ::getppid() << "\n";
  vt::CommonOptions opts;
  opts.output_dir = out;
  try {
    vt::begin_run(opts, vt::Config::from_string("a: 1"));
    BOOST_FAIL("expected the lock to refuse");
  } catch (const vt::UsageError& e) {
    BOOST_TEST(std::string(e.what()).find("PID " + std::to_string(::getppid())) != std::string::npos, e.what());
  }
  BOOST_TEST(!vt::run_started());
  BOOST_TEST(std::stol(read_all(out / ".vc3d.lock")) == ::getppid());  // not taken over
  // A dead process's lock is stale: replaced, then released at the end.
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ::waitpid(child, nullptr, 0);
  std::ofstream(out / ".vc3d.lock") << child << "\n";
  BOOST_TEST(run_tool({"--output-dir", out.string()}, ok) == 0);
  BOOST_TEST(!fs::exists(out / ".vc3d.lock"));
}

BOOST_AUTO_TEST_CASE(configs_are_found_outside_the_checkout) {
  // From a folder without configs/, "configs/x.yaml" and "x.yaml" name the source tree's recipe
  // (the build-tree default; installed tools look in <prefix>/share/vc3d/configs first, which
  // tests/consumer checks); $VC3D_CONFIG_DIR comes before both; a path that exists wins.
  TempDir dir{"vc3d_tool_main"};
  const fs::path cwd = fs::current_path();
  fs::current_path(dir.path);
  const fs::path source = fs::path(VC3D_SOURCE_DIR) / "configs" / "nerf_lego_fast.yaml";
  BOOST_TEST(fs::equivalent(vt::config_path("configs/nerf_lego_fast.yaml"), source));
  BOOST_TEST(fs::equivalent(vt::config_path("nerf_lego_fast.yaml"), source));
  std::ofstream(dir.path / "mine.yaml") << "a: 1\n";
  BOOST_TEST(vt::config_path("mine.yaml") == fs::path("mine.yaml"));
  fs::create_directories(dir.path / "own");
  std::ofstream(dir.path / "own" / "nerf_lego_fast.yaml") << "a: 2\n";
  ::setenv("VC3D_CONFIG_DIR", (dir.path / "own").c_str(), 1);
  BOOST_TEST(vt::config_path("configs/nerf_lego_fast.yaml") == dir.path / "own" / "nerf_lego_fast.yaml");
  ::unsetenv("VC3D_CONFIG_DIR");
  try {
    vt::config_path("configs/no_such_recipe.yaml");
    BOOST_ERROR("no exception for a missing recipe");
  } catch (const vt::ConfigError& e) {
    const std::string what = e.what();
    BOOST_TEST(what.find("no_such_recipe.yaml") != std::string::npos, what);
    BOOST_TEST(what.find((fs::path(VC3D_SOURCE_DIR) / "configs").string()) != std::string::npos, what);
  }
  fs::current_path(cwd);
}

BOOST_AUTO_TEST_SUITE_END()

BOOST_AUTO_TEST_SUITE(interrupt)

// Runs `body` in a child process and returns its exit code (-1 when killed by a signal).
int in_child(const std::function<void()>& body) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    body();
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

BOOST_AUTO_TEST_CASE(first_signal_sets_the_flag_inside_a_scope_second_exits) {
  // No scope: the signal exits at once with 128 + signal.
  BOOST_TEST(in_child([] {
               vc3d::install_interrupt_handlers();
               ::raise(SIGINT);
               ::_exit(7);
             }) == 130);
  // In a scope: the flag is set and the process goes on; a second signal exits.
  BOOST_TEST(in_child([] {
               vc3d::install_interrupt_handlers();
               vc3d::InterruptibleScope scope;
               ::raise(SIGTERM);
               if (!vc3d::interrupt_requested() || vc3d::interrupt_signal() != SIGTERM) ::_exit(3);
               ::raise(SIGTERM);
               ::_exit(7);
             }) == 143);
  // The immediate exit removes the lock named for cleanup.
  TempDir dir{"vc3d_tool_main"};
  const fs::path lock = dir.path / ".vc3d.lock";
  std::ofstream(lock) << "1\n";
  BOOST_TEST(in_child([&] {
               vc3d::install_interrupt_handlers();
               vc3d::set_exit_cleanup_path(lock.string());
               ::raise(SIGTERM);
             }) == 143);
  BOOST_TEST(!fs::exists(lock));
}

BOOST_AUTO_TEST_CASE(interrupted_message_says_where_and_how_to_resume) {
  vc3d::request_interrupt(SIGTERM);
  const vc3d::Interrupted e = vt::interrupted_with_checkpoint("step 12", "/x/checkpoint.pt");
  vc3d::clear_interrupt();
  BOOST_TEST(e.exit_code() == 143);
  const std::string what = e.what();
  BOOST_TEST(what.find("SIGTERM at step 12") != std::string::npos, what);
  BOOST_TEST(what.find("/x/checkpoint.pt") != std::string::npos, what);
  BOOST_TEST(what.find("--resume") != std::string::npos, what);
  BOOST_TEST(!vc3d::interrupt_requested());
}

BOOST_AUTO_TEST_SUITE_END()
