// check_zip_archive and check_torch_archive on archives written byte by byte here (the layout of APPNOTE.TXT 4.3, as
// PyTorch's writer lays it out: local headers and data, central directory, ZIP64 end record and
// locator, end record), each damage named in the error, and on the shipped checkpoints.
#include "vc3d/common/zip_archive_check.h"

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <unistd.h>

#include <boost/test/unit_test.hpp>

#include "test_files.h"
#include "vc3d/common/input_error.h"

namespace fs = std::filesystem;

using vc3d::testing::TempDir;

namespace {

// The slow, obvious CRC-32 (reflected polynomial 0xEDB88320, initial and final XOR 0xFFFFFFFF).
std::uint32_t crc32_reference(const std::string& bytes) {
  std::uint32_t crc = 0xFFFFFFFF;
  for (const char c : bytes) {
    crc ^= static_cast<unsigned char>(c);
    for (int bit = 0; bit < 8; ++bit) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

void put(std::string& s, std::uint64_t value, int bytes) {
  for (int i = 0; i < bytes; ++i) s += static_cast<char>((value >> (8 * i)) & 0xFF);
}
void poke(std::string& s, std::size_t at, std::uint64_t value, int bytes) {
  for (int i = 0; i < bytes; ++i) s[at + i] = static_cast<char>((value >> (8 * i)) & 0xFF);
}

// `data` as a deflate stream of stored blocks (BTYPE 00, at most 65535 bytes each): valid
// deflate that inflates to `data`, written without a compressor.
std::string deflate_stored_blocks(const std::string& data) {
  std::string s;
  std::size_t at = 0;
  do {
    const std::size_t n = std::min<std::size_t>(data.size() - at, 0xFFFF);
    s += static_cast<char>(at + n == data.size() ? 1 : 0);  // BFINAL on the last block
    put(s, n, 2);
    put(s, 0xFFFF ^ n, 2);
    s += data.substr(at, n);
    at += n;
  } while (at < data.size());
  return s;
}

struct Record {
  Record(std::string n, std::string d, std::uint16_t m = 0) : name(std::move(n)), data(std::move(d)), method(m) {}
  std::string name;
  std::string data;                   // the uncompressed contents (sizes and CRC-32 come from it)
  std::uint16_t method = 0;           // 0 stored, 8 deflate (stored blocks), anything else as 0
  std::optional<std::string> stored;  // the bytes written instead of the encoded data
  std::optional<std::string> local_name;  // the local header's name instead of `name`
};

struct ZipOptions {
  bool zip64_end = true;       // ZIP64 end record and locator (PyTorch always writes them)
  bool zip64_entries = false;  // saturated sizes and offsets in the central directory, values in
                               // ZIP64 extra fields
};

// Where the writer put things, for tests that damage them.
struct Layout {
  std::vector<std::size_t> local, data, central;
  std::size_t zip64_end = 0, locator = 0, end = 0;
};

std::string write_zip(const std::vector<Record>& records, const ZipOptions& o = {}, Layout* layout = nullptr) {
  Layout l;
  std::string z;
  std::vector<std::uint64_t> compressed;
  for (const auto& r : records) {
    const std::string bytes = r.stored ? *r.stored : r.method == 8 ? deflate_stored_blocks(r.data) : r.data;
    const std::string& local_name = r.local_name ? *r.local_name : r.name;
    compressed.push_back(bytes.size());
    l.local.push_back(z.size());
    put(z, 0x04034b50, 4);
    put(z, 20, 2);  // version needed
    put(z, 0, 2);   // flags
    put(z, r.method, 2);
    put(z, 0, 4);  // time, date
    put(z, crc32_reference(r.data), 4);
    put(z, bytes.size(), 4);
    put(z, r.data.size(), 4);
    put(z, local_name.size(), 2);
    put(z, 0, 2);  // extra
    z += local_name;
    l.data.push_back(z.size());
    z += bytes;
  }
  const std::size_t directory = z.size();
  for (std::size_t i = 0; i < records.size(); ++i) {
    const auto& r = records[i];
    std::string extra;
    if (o.zip64_entries) {
      put(extra, 0x0001, 2);
      put(extra, 24, 2);
      put(extra, r.data.size(), 8);
      put(extra, compressed[i], 8);
      put(extra, l.local[i], 8);
    }
    const std::uint64_t saturated = 0xFFFFFFFF;
    l.central.push_back(z.size());
    put(z, 0x02014b50, 4);
    put(z, 45, 2);  // made by
    put(z, 20, 2);  // needed
    put(z, 0, 2);   // flags
    put(z, r.method, 2);
    put(z, 0, 4);  // time, date
    put(z, crc32_reference(r.data), 4);
    put(z, o.zip64_entries ? saturated : compressed[i], 4);
    put(z, o.zip64_entries ? saturated : r.data.size(), 4);
    put(z, r.name.size(), 2);
    put(z, extra.size(), 2);
    put(z, 0, 2);  // comment
    put(z, 0, 2);  // disk
    put(z, 0, 2);  // internal attributes
    put(z, 0, 4);  // external attributes
    put(z, o.zip64_entries ? saturated : l.local[i], 4);
    z += r.name;
    z += extra;
  }
  const std::size_t directory_size = z.size() - directory;
  if (o.zip64_end) {
    l.zip64_end = z.size();
    put(z, 0x06064b50, 4);
    put(z, 44, 8);
    put(z, 45, 2);
    put(z, 45, 2);
    put(z, 0, 4);
    put(z, 0, 4);
    put(z, records.size(), 8);
    put(z, records.size(), 8);
    put(z, directory_size, 8);
    put(z, directory, 8);
    l.locator = z.size();
    put(z, 0x07064b50, 4);
    put(z, 0, 4);
    put(z, l.zip64_end, 8);
    put(z, 1, 4);
  }
  l.end = z.size();
  put(z, 0x06054b50, 4);
  put(z, 0, 2);
  put(z, 0, 2);
  put(z, records.size(), 2);
  put(z, records.size(), 2);
  put(z, directory_size, 4);
  put(z, directory, 4);
  put(z, 0, 2);  // comment
  if (layout) *layout = l;
  return z;
}

std::string random_bytes(std::size_t n, std::uint32_t seed) {
  std::mt19937 gen(seed);
  std::string s(n, '\0');
  for (auto& c : s) c = static_cast<char>(gen() & 0xFF);
  return s;
}

// A small PyTorch-like archive: a tensor record, a deflated code record, an empty one, a version.
std::vector<Record> sample_records() {
  return {{"archive/data/0", random_bytes(1000, 1)},
          {"archive/code/__torch__.py", "class Module:\n  __parameters__ = []\n", 8},
          {"archive/empty", ""},
          {"archive/version", "3\n"}};
}

void check_zip(const fs::path& path) { vc3d::check_zip_archive(path); }
void check_torch(const fs::path& path) { vc3d::check_torch_archive(path, 1, 10); }  // libtorch 1.13's range

// check(path) throws InputError whose message starts with "<path>: " and contains `words`.
boost::test_tools::assertion_result refused(const fs::path& path, const std::string& words,
                                            void (*check)(const fs::path&) = check_zip) {
  boost::test_tools::assertion_result r(false);
  try {
    check(path);
    r.message() << "no exception";
  } catch (const vc3d::InputError& e) {
    const std::string m = e.what();
    r = boost::test_tools::assertion_result(m.rfind(path.string() + ": ", 0) == 0 && m.find(words) != std::string::npos);
    r.message() << "message: " << m << " (expected the path and '" << words << "')";
  } catch (const std::exception& e) {
    r.message() << "not an InputError: " << e.what();
  }
  return r;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(zip_archive_check)

BOOST_AUTO_TEST_CASE(reference_crc_gives_the_standard_check_value) {
  BOOST_TEST(crc32_reference("123456789") == 0xCBF43926u);  // the CRC-32 catalogue's check value
  BOOST_TEST(crc32_reference("") == 0u);
}

BOOST_AUTO_TEST_CASE(valid_archives_pass) {
  TempDir dir{"vc3d_zip_check"};
  auto records = sample_records();
  // Many times the 64 KiB read chunk, stored and deflated (several stored blocks).
  records.push_back({"archive/data/1", random_bytes(2500000, 2)});
  records.push_back({"archive/code/big.py", random_bytes(1500000, 3), 8});
  for (const bool zip64_end : {true, false}) {
    for (const bool zip64_entries : {false, true}) {
      BOOST_TEST_CONTEXT("zip64_end " << zip64_end << ", zip64_entries " << zip64_entries) {
        const auto p = dir.write("ok.pt", write_zip(records, {zip64_end, zip64_entries}));
        BOOST_CHECK_NO_THROW(vc3d::check_zip_archive(p));
      }
    }
  }
  BOOST_CHECK_NO_THROW(vc3d::check_zip_archive(dir.write("none.zip", write_zip({}))));  // no entries
}

BOOST_AUTO_TEST_CASE(shipped_checkpoints_pass) {
  // Written by libtorch 1.13: ZIP64 end records, data descriptors, deflated code records.
  for (const fs::path& p : {fs::path(VC3D_DATA_DIR) / "nerf" / "lego_fast.pt",
                           fs::path(VC3D_DATA_DIR) / "nerf" / "lego_mlp.pt",
                           fs::path(VC3D_SOURCE_DIR) / "tests" / "fuzz" / "corpus" / "checkpoint" / "small_grid_field.pt"}) {
    BOOST_TEST_CONTEXT(p) {
      BOOST_CHECK_NO_THROW(vc3d::check_zip_archive(p));
      BOOST_CHECK_NO_THROW(check_torch(p));
    }
  }
}

// The layout libtorch's reader refuses only after allocating its zip state (then leaked).
BOOST_AUTO_TEST_CASE(torch_layout_is_checked_as_libtorch_reads_it) {
  TempDir dir{"vc3d_zip_check"};
  const auto zip = [&](const std::string& name, const std::vector<Record>& records) {
    return dir.write(name, write_zip(records));
  };
  // The version at either place, found without case, after white space, deflated or stored.
  BOOST_CHECK_NO_THROW(check_torch(zip("ok.pt", sample_records())));
  BOOST_CHECK_NO_THROW(check_torch(zip("data.pt", {{"archive/data.pkl", "x"}, {"archive/.data/version", " 10\n", 8}})));
  BOOST_CHECK_NO_THROW(check_torch(zip("case.pt", {{"Archive/data.pkl", "x"}, {"archive/VERSION", "1"}})));
  // .data/version is the one read when both are there.
  BOOST_TEST(refused(zip("both.pt", {{"archive/data.pkl", "x"}, {"archive/version", "3"}, {"archive/.data/version", "11"}}),
                     "record 'archive/.data/version': format version 11; this libtorch reads versions 1 to 10",
                     check_torch));
  BOOST_TEST(refused(zip("none.pt", {}), "a zip archive with no records; expected a PyTorch archive", check_torch));
  BOOST_TEST(refused(zip("flat.pt", {{"version", "3"}}), "its first record 'version' is not in a folder", check_torch));
  BOOST_TEST(refused(zip("lost.pt", {{"archive/data.pkl", "x"}, {"other/version", "3"}}),
                     "no version record ('archive/.data/version' or 'archive/version')", check_torch));
  BOOST_TEST(refused(zip("text.pt", {{"archive/version", "three"}}),
                     "record 'archive/version' holds 'three'; expected the archive's format version, a number from 1 to 10",
                     check_torch));
  BOOST_TEST(refused(zip("zero.pt", {{"archive/version", "0\n"}}), "format version 0; this libtorch reads", check_torch));
  BOOST_TEST(refused(zip("huge.pt", {{"archive/version", "99999999999999999999"}}),
                     "format version 99999999999999999999; this libtorch reads", check_torch));
  BOOST_TEST(refused(zip("long.pt", {{"archive/version", std::string(65, '1')}}), "holds 65 bytes", check_torch));
  BOOST_TEST(refused(dir.write("empty.pt", ""), "empty file", check_torch));  // check_zip_archive's checks first
}

BOOST_AUTO_TEST_CASE(a_flipped_data_byte_fails_the_crc) {
  TempDir dir{"vc3d_zip_check"};
  Layout l;
  const std::string good = write_zip(sample_records(), {}, &l);
  std::string bad = good;
  bad[l.data[0] + 500] ^= 0x10;
  BOOST_TEST(refused(dir.write("a.pt", bad), "record 'archive/data/0' fails its CRC-32 check (the file is damaged)"));
  bad = good;
  bad[l.data[1] + 5 + 3] ^= 0x01;  // inside the deflated record's stored block, after its 5-byte header
  BOOST_TEST(refused(dir.write("b.pt", bad), "record 'archive/code/__torch__.py' fails its CRC-32 check"));
}

BOOST_AUTO_TEST_CASE(truncated_files_are_refused) {
  TempDir dir{"vc3d_zip_check"};
  const std::string good = write_zip(sample_records());
  for (const std::size_t size : {good.size() - 1, good.size() - 22, good.size() / 2, std::size_t{10}}) {
    BOOST_TEST(refused(dir.write("t.pt", good.substr(0, size)), "truncated"), "kept " << size << " bytes");
  }
}

BOOST_AUTO_TEST_CASE(end_records_pointing_outside_the_file_are_refused) {
  TempDir dir{"vc3d_zip_check"};
  Layout l;
  const std::string plain = write_zip(sample_records(), {false, false}, &l);
  std::string bad = plain;
  poke(bad, l.end + 16, 0x00FFFFFF, 4);  // central directory offset
  BOOST_TEST(refused(dir.write("a.pt", bad), "central directory (offset 16777215"));
  BOOST_TEST(refused(dir.write("a.pt", bad), "lies outside the file"));
  bad = plain;
  poke(bad, l.end + 12, 0x7FFFFFFF, 4);  // central directory size
  BOOST_TEST(refused(dir.write("b.pt", bad), "lies outside the file"));
  bad = plain;
  poke(bad, l.end + 8, 1000, 2);  // entries on this disk and in all
  poke(bad, l.end + 10, 1000, 2);
  BOOST_TEST(refused(dir.write("c.pt", bad), "cannot hold 1000 entries"));

  const std::string zip64 = write_zip(sample_records(), {true, false}, &l);
  bad = zip64;
  poke(bad, l.end + 16, 0xFFFFFFFF, 4);          // saturated: the ZIP64 value counts
  poke(bad, l.zip64_end + 48, 1ull << 40, 8);    // which is outside
  BOOST_TEST(refused(dir.write("d.pt", bad), "central directory (offset 1099511627776"));
  bad = zip64;
  poke(bad, l.locator + 8, 1ull << 40, 8);  // the locator's ZIP64 end record offset
  BOOST_TEST(refused(dir.write("e.pt", bad), "ZIP64 end record (offset 1099511627776) lies outside the file"));
  bad = zip64;
  poke(bad, l.zip64_end + 32, 3, 8);  // entry count: 4 in the end record, 3 in the ZIP64 one
  BOOST_TEST(refused(dir.write("f.pt", bad), "disagree"));
}

BOOST_AUTO_TEST_CASE(a_damaged_central_directory_is_refused) {
  TempDir dir{"vc3d_zip_check"};
  Layout l;
  const std::string good = write_zip(sample_records(), {}, &l);
  std::string bad = good;
  bad[l.central[2]] = 'Q';
  BOOST_TEST(refused(dir.write("a.pt", bad), "no signature at its central directory entry 3 of 4"));
  bad = good;
  poke(bad, l.central[1] + 8, 1, 2);  // flags: encrypted
  BOOST_TEST(refused(dir.write("b.pt", bad), "record 'archive/code/__torch__.py' is encrypted"));
  bad = good;
  poke(bad, l.central[3] + 8, 0x20, 2);  // flags: compressed patched data (fuzz_checkpoint)
  BOOST_TEST(refused(dir.write("p.pt", bad), "record 'archive/version' holds patched data"));
  bad = good;
  poke(bad, l.central[3] + 42, l.central[0], 4);  // a local header offset inside the directory
  BOOST_TEST(refused(dir.write("c.pt", bad), "record 'archive/version': its local header (offset"));
  bad = good;
  poke(bad, l.central[0] + 42, 7, 4);  // a local header offset with no header there
  BOOST_TEST(refused(dir.write("d.pt", bad), "no local header signature at offset 7"));
}

BOOST_AUTO_TEST_CASE(a_local_name_that_differs_from_the_central_one_is_refused) {
  TempDir dir{"vc3d_zip_check"};
  auto records = sample_records();
  records[0].local_name = "archive/dat4/0";
  BOOST_TEST(refused(dir.write("a.pt", write_zip(records)),
                     "record 'archive/data/0' is named 'archive/dat4/0' in its local header"));
  records[0].local_name = "archive/data/0/";  // longer
  BOOST_TEST(refused(dir.write("b.pt", write_zip(records)), "in its local header"));
}

BOOST_AUTO_TEST_CASE(unsupported_or_damaged_compression_is_refused) {
  TempDir dir{"vc3d_zip_check"};
  auto records = sample_records();
  records[1].method = 12;  // bzip2
  BOOST_TEST(refused(dir.write("a.pt", write_zip(records)),
                     "record 'archive/code/__torch__.py' uses compression method 12; only 0 (stored) and 8 (deflate)"));
  // Stored with different sizes.
  records = sample_records();
  records[3].stored = "3\n\n";
  BOOST_TEST(refused(dir.write("b.pt", write_zip(records)), "is stored with a compressed size of 3 bytes"));
  // Deflate: a reserved block type, a stream longer than recorded, one that stops early, bytes
  // after the final block.
  const std::string data = records[1].data, blocks = deflate_stored_blocks(data);
  records = sample_records();
  records[1].stored = "\x07" + blocks.substr(1);  // BFINAL 1, BTYPE 11
  BOOST_TEST(refused(dir.write("c.pt", write_zip(records)), "its deflate data is damaged (zlib: invalid block type)"));
  records[1].stored = deflate_stored_blocks(data + "x");
  BOOST_TEST(refused(dir.write("d.pt", write_zip(records)), "inflates to more than its recorded"));
  records[1].stored = blocks.substr(0, blocks.size() - 4);
  BOOST_TEST(refused(dir.write("e.pt", write_zip(records)), "its deflate stream is cut short"));
  records[1].stored = blocks + "tail";
  BOOST_TEST(refused(dir.write("f.pt", write_zip(records)), "its deflate stream ends before its recorded"));
  records[1].stored = deflate_stored_blocks(data.substr(1));
  BOOST_TEST(refused(dir.write("g.pt", write_zip(records)), "inflates to " + std::to_string(data.size() - 1) + " bytes"));
}

BOOST_AUTO_TEST_CASE(overlapping_records_are_refused) {
  TempDir dir{"vc3d_zip_check"};
  Layout l;
  std::vector<Record> records{{"archive/a", "same bytes"}, {"archive/a", "same bytes"}};
  std::string bad = write_zip(records, {}, &l);
  poke(bad, l.central[1] + 42, l.local[0], 4);  // both entries name the first local header
  BOOST_TEST(refused(dir.write("a.pt", bad), "records 'archive/a' and 'archive/a' overlap"));
}

BOOST_AUTO_TEST_CASE(empty_missing_and_non_zip_files_are_refused) {
  TempDir dir{"vc3d_zip_check"};
  BOOST_TEST(refused(dir.write("empty.pt", ""), "empty file, not a zip archive"));
  BOOST_TEST(refused(dir.write("text.pt", "not a checkpoint at all"), "not a zip archive"));
  BOOST_TEST(refused(dir.write("noise.pt", random_bytes(100000, 4)), "not a zip archive"));
  BOOST_TEST(refused(dir.path / "missing.pt", "cannot open"));
  BOOST_TEST(refused(dir.path, "not a regular file"));
  // A name with control bytes is printed escaped.
  auto records = sample_records();
  records[0].name = std::string("archive/\x01\n'", 11);
  Layout l;
  std::string bad = write_zip(records, {}, &l);
  bad[l.data[0]] ^= 0x01;
  BOOST_TEST(refused(dir.write("names.pt", bad), "record 'archive/\\x01\\x0A\\x27' fails its CRC-32 check"));
}

BOOST_AUTO_TEST_SUITE_END()
