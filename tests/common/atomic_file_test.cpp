#include "vc3d/common/atomic_file.h"
#include "vc3d/common/deferred_sync.h"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <boost/test/unit_test.hpp>

#include "test_files.h"

namespace fs = std::filesystem;

using vc3d::testing::TempDir;

namespace {

std::string read_all(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::size_t entries(const fs::path& dir) {
  return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

}  // namespace

BOOST_AUTO_TEST_SUITE(atomic_file)

BOOST_AUTO_TEST_CASE(writes_exact_bytes_and_creates_parents) {
  TempDir dir{"vc3d_atomic"};
  const fs::path target = dir.path / "a" / "b" / "out.bin";
  const std::string bytes("x\0y\n", 4);
  vc3d::write_text_atomically(target, bytes);
  BOOST_TEST(read_all(target) == bytes);
  BOOST_TEST(entries(target.parent_path()) == 1u);  // no temporary left behind
}

BOOST_AUTO_TEST_CASE(failed_writer_leaves_old_file_and_no_temporary) {
  TempDir dir{"vc3d_atomic"};
  const fs::path target = dir.path / "out.txt";
  vc3d::write_text_atomically(target, "old");
  BOOST_CHECK_THROW(vc3d::write_atomically(target,
                                           [](const fs::path& tmp) {
                                             std::ofstream(tmp) << "half";
                                             throw std::runtime_error("writer failed");
                                           }),
                    std::runtime_error);
  BOOST_TEST(read_all(target) == "old");
  BOOST_TEST(entries(dir.path) == 1u);
}

BOOST_AUTO_TEST_CASE(temporary_keeps_the_extension) {
  TempDir dir{"vc3d_atomic"};
  fs::path seen;
  vc3d::write_atomically(dir.path / "image.png", [&](const fs::path& tmp) {
    seen = tmp;
    std::ofstream(tmp) << "png";
  });
  BOOST_TEST(seen.extension() == ".png");
  BOOST_TEST(seen.parent_path() == dir.path);
}

BOOST_AUTO_TEST_CASE(writer_that_writes_nothing_is_an_error) {
  TempDir dir{"vc3d_atomic"};
  BOOST_CHECK_THROW(vc3d::write_atomically(dir.path / "x.txt", [](const fs::path&) {}),
                    std::runtime_error);
  BOOST_TEST(!fs::exists(dir.path / "x.txt"));
}

BOOST_AUTO_TEST_CASE(flushes_name_files_and_folders) {
  TempDir dir{"vc3d_atomic"};
  vc3d::write_text_atomically(dir.path / "a.txt", "abc");
  BOOST_CHECK_NO_THROW(vc3d::sync_file(dir.path / "a.txt"));
  BOOST_CHECK_NO_THROW(vc3d::sync_folder(dir.path));
  try {
    vc3d::sync_file(dir.path / "missing.txt");
    BOOST_FAIL("expected an error");
  } catch (const std::runtime_error& e) {
    BOOST_TEST(std::string(e.what()).find("missing.txt") != std::string::npos);
  }
  BOOST_CHECK_THROW(vc3d::sync_folder(dir.path / "no_folder"), std::runtime_error);
}

// Inside DeferredSync scopes (nested, and from two threads) files are still written whole and
// renamed into place; the scope's one flush at its end does not throw, even for a folder that
// is gone by then.
BOOST_AUTO_TEST_CASE(deferred_flushes_keep_writes_whole) {
  TempDir dir{"vc3d_atomic"};
  {
    vc3d::DeferredSync outer(dir.path);
    {
      vc3d::DeferredSync inner(dir.path / "gone");
      std::thread other([&] { vc3d::write_text_atomically(dir.path / "b.txt", std::string(4096, 'b')); });
      vc3d::write_text_atomically(dir.path / "a.txt", "first");
      vc3d::write_text_atomically(dir.path / "a.txt", "second");
      other.join();
    }
    BOOST_TEST(read_all(dir.path / "a.txt") == "second");
    BOOST_TEST(read_all(dir.path / "b.txt") == std::string(4096, 'b'));
    BOOST_TEST(entries(dir.path) == 2u);  // no temporaries left
  }
  vc3d::write_text_atomically(dir.path / "c.txt", "flushed");
  BOOST_TEST(read_all(dir.path / "c.txt") == "flushed");
}

BOOST_AUTO_TEST_SUITE_END()
