#include "vc3d/common/zip_archive_check.h"

#include <algorithm>
#include <charconv>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include "vc3d/common/input_error.h"

// Layouts from PKWARE's APPNOTE.TXT (6.3.x), sections 4.3.7 (local file header), 4.3.12 (central
// directory header), 4.3.14-4.3.16 (ZIP64 end record, ZIP64 locator, end of central directory
// record) and 4.5.3 (ZIP64 extended information extra field). All fields are little-endian.

namespace vc3d {
namespace {

constexpr std::uint32_t kLocalSignature = 0x04034b50;
constexpr std::uint32_t kCentralSignature = 0x02014b50;
constexpr std::uint32_t kEndSignature = 0x06054b50;
constexpr std::uint32_t kZip64EndSignature = 0x06064b50;
constexpr std::uint32_t kZip64LocatorSignature = 0x07064b50;
constexpr std::uint64_t kLocalSize = 30, kCentralSize = 46, kEndSize = 22;
constexpr std::uint64_t kZip64EndSize = 56, kZip64LocatorSize = 20;
constexpr std::uint64_t kMaxComment = 0xFFFF;
constexpr std::uint16_t kZip64ExtraId = 0x0001;
constexpr std::uint16_t kEncryptedFlags = 0x0001 | 0x0040;  // bit 0: encrypted, bit 6: strong
constexpr std::uint16_t kPatchedFlag = 0x0020;               // bit 5: compressed patched data
constexpr std::uint16_t kStored = 0, kDeflated = 8;
constexpr std::uint16_t kSaturated16 = 0xFFFF;
constexpr std::uint32_t kSaturated32 = 0xFFFFFFFF;
// Bytes read (and inflated) at a time: small enough for malloc to reuse heap memory (1 MiB
// buffers, mapped and faulted in afresh on every call, cost 1.4 ms), large enough for few reads.
constexpr std::size_t kChunk = std::size_t{64} << 10;

std::uint16_t u16(const unsigned char* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }
std::uint32_t u32(const unsigned char* p) {
  return static_cast<std::uint32_t>(u16(p)) | (static_cast<std::uint32_t>(u16(p + 2)) << 16);
}
std::uint64_t u64(const unsigned char* p) {
  return static_cast<std::uint64_t>(u32(p)) | (static_cast<std::uint64_t>(u32(p + 4)) << 32);
}

// offset + length <= limit, without overflow.
bool fits(std::uint64_t offset, std::uint64_t length, std::uint64_t limit) {
  return offset <= limit && length <= limit - offset;
}

// A record name as it can be printed: at most 200 characters, bytes outside printable ASCII
// (and the quote) as \xNN.
std::string printable(const std::string& name) {
  std::string s;
  for (const char c : name) {
    const auto b = static_cast<unsigned char>(c);
    if (b >= 0x20 && b < 0x7F && b != '\'') {
      s += c;
    } else {
      char hex[5];
      std::snprintf(hex, sizeof hex, "\\x%02X", b);
      s += hex;
    }
    if (s.size() >= 200) return s + "...";
  }
  return s;
}

// The archive open for positioned reads; every problem is an InputError naming the file.
class ArchiveFile {
 public:
  explicit ArchiveFile(const std::filesystem::path& path) : path_(path) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) fail(std::string("cannot open: ") + std::strerror(errno));
    struct stat st {};
    if (::fstat(fd_, &st) != 0) {
      const int err = errno;
      ::close(fd_);
      fail(std::string("cannot stat: ") + std::strerror(err));
    }
    if (!S_ISREG(st.st_mode)) {
      ::close(fd_);
      fail("not a regular file");
    }
    size_ = static_cast<std::uint64_t>(st.st_size);
  }
  ~ArchiveFile() { ::close(fd_); }
  ArchiveFile(const ArchiveFile&) = delete;
  ArchiveFile& operator=(const ArchiveFile&) = delete;

  std::uint64_t size() const { return size_; }

  // Reads exactly n bytes at offset (the caller has checked that they lie inside the file).
  void read(std::uint64_t offset, void* buffer, std::size_t n) const {
    auto* p = static_cast<char*>(buffer);
    while (n > 0) {
      const ssize_t got = ::pread(fd_, p, n, static_cast<off_t>(offset));
      if (got < 0) {
        if (errno == EINTR) continue;
        fail("read error at offset " + std::to_string(offset) + ": " + std::strerror(errno));
      }
      if (got == 0) fail("truncated while being read (ends before offset " + std::to_string(offset) + ")");
      p += got;
      offset += static_cast<std::uint64_t>(got);
      n -= static_cast<std::size_t>(got);
    }
  }

  [[noreturn]] void fail(const std::string& what) const { throw InputError(path_.string() + ": " + what); }

 private:
  std::filesystem::path path_;
  int fd_ = -1;
  std::uint64_t size_ = 0;
};

// Where the central directory is, from the end records.
struct Directory {
  std::uint64_t entries = 0;
  std::uint64_t offset = 0;
  std::uint64_t size = 0;
  std::uint64_t limit = 0;  // where the end records start: the directory ends at or before it
};

// One central directory entry, with its ZIP64 values applied.
struct Entry {
  std::string name;
  std::uint16_t flags = 0, method = 0;
  std::uint32_t crc = 0;
  std::uint64_t compressed = 0, uncompressed = 0, local_offset = 0;
  std::uint64_t data_offset = 0;  // from the local header
};

Directory find_directory(const ArchiveFile& file) {
  const std::uint64_t size = file.size();
  if (size == 0) file.fail("empty file, not a zip archive");
  const char* no_end = "not a zip archive, or truncated (no end-of-central-directory record at its end)";
  if (size < kEndSize) file.fail(no_end);
  const std::uint64_t tail_size = std::min(size, kEndSize + kMaxComment);
  std::vector<unsigned char> tail(tail_size);
  file.read(size - tail_size, tail.data(), tail.size());
  // The last signature whose comment ends exactly at the end of the file.
  std::uint64_t at = tail_size;
  for (std::uint64_t p = tail_size - kEndSize + 1; p-- > 0;) {
    if (u32(&tail[p]) == kEndSignature && p + kEndSize + u16(&tail[p + 20]) == tail_size) {
      at = p;
      break;
    }
  }
  if (at == tail_size) file.fail(no_end);
  const unsigned char* e = &tail[at];
  const std::uint64_t end_offset = size - tail_size + at;
  std::uint32_t disk = u16(e + 4), directory_disk = u16(e + 6);
  std::uint64_t disk_entries = u16(e + 8);
  Directory d;
  d.entries = u16(e + 10);
  d.size = u32(e + 12);
  d.offset = u32(e + 16);
  d.limit = end_offset;

  // ZIP64: a locator just before the end record points to the ZIP64 end record, whose values win.
  unsigned char locator[kZip64LocatorSize];
  if (end_offset >= kZip64LocatorSize) {
    const std::uint64_t locator_offset = end_offset - kZip64LocatorSize;
    file.read(locator_offset, locator, sizeof locator);
    if (u32(locator) == kZip64LocatorSignature) {
      const std::uint64_t record_offset = u64(locator + 8);
      const std::uint32_t total_disks = u32(locator + 16);
      if (u32(locator + 4) != 0 || total_disks > 1)
        file.fail("a multi-disk zip archive (" + std::to_string(total_disks) + " disks), not supported");
      if (!fits(record_offset, kZip64EndSize, locator_offset))
        file.fail("damaged zip archive: its ZIP64 end record (offset " + std::to_string(record_offset) +
                  ") lies outside the file, before its locator at offset " + std::to_string(locator_offset));
      unsigned char r[kZip64EndSize];
      file.read(record_offset, r, sizeof r);
      if (u32(r) != kZip64EndSignature)
        file.fail("damaged zip archive: no ZIP64 end record where its locator points (offset " +
                  std::to_string(record_offset) + ")");
      const std::uint64_t record_size = u64(r + 4);  // what follows the size field
      if (record_size < kZip64EndSize - 12 || record_size != locator_offset - record_offset - 12)
        file.fail("damaged zip archive: its ZIP64 end record's size (" + std::to_string(record_size) +
                  " bytes) does not reach its locator");
      const std::uint64_t entries = u64(r + 32), dir_size = u64(r + 40), dir_offset = u64(r + 48);
      if ((d.entries != kSaturated16 && d.entries != entries) ||
          (d.size != kSaturated32 && d.size != dir_size) || (d.offset != kSaturated32 && d.offset != dir_offset))
        file.fail("damaged zip archive: its end record and ZIP64 end record disagree (" +
                  std::to_string(d.entries) + " / " + std::to_string(entries) + " entries, directory of " +
                  std::to_string(d.size) + " / " + std::to_string(dir_size) + " bytes at offset " +
                  std::to_string(d.offset) + " / " + std::to_string(dir_offset) + ")");
      disk = u32(r + 16);
      directory_disk = u32(r + 20);
      disk_entries = u64(r + 24);
      d.entries = entries;
      d.size = dir_size;
      d.offset = dir_offset;
      d.limit = record_offset;
    }
  }
  if (disk != 0 || directory_disk != 0 || disk_entries != d.entries)
    file.fail("a multi-disk zip archive (disk " + std::to_string(disk) + "), not supported");
  if (!fits(d.offset, d.size, d.limit))
    file.fail("damaged zip archive: its central directory (offset " + std::to_string(d.offset) + ", " +
              std::to_string(d.size) + " bytes) lies outside the file (" + std::to_string(size) +
              " bytes, end records at offset " + std::to_string(d.limit) + ")");
  if (d.entries > d.size / kCentralSize)
    file.fail("damaged zip archive: a central directory of " + std::to_string(d.size) + " bytes cannot hold " +
              std::to_string(d.entries) + " entries");
  return d;
}

// Reads the central directory entry at `offset` (advanced past it).
Entry read_entry(const ArchiveFile& file, const Directory& d, std::uint64_t index, std::uint64_t& offset) {
  const std::uint64_t end = d.offset + d.size;
  const std::string which = "central directory entry " + std::to_string(index + 1) + " of " + std::to_string(d.entries);
  if (!fits(offset, kCentralSize, end))
    file.fail("damaged zip archive: the central directory ends inside its " + which);
  unsigned char h[kCentralSize];
  file.read(offset, h, sizeof h);
  if (u32(h) != kCentralSignature)
    file.fail("damaged zip archive: no signature at its " + which + " (offset " + std::to_string(offset) + ")");
  Entry e;
  e.flags = u16(h + 8);
  e.method = u16(h + 10);
  e.crc = u32(h + 16);
  e.compressed = u32(h + 20);
  e.uncompressed = u32(h + 24);
  const std::uint16_t name_size = u16(h + 28), extra_size = u16(h + 30), comment_size = u16(h + 32);
  std::uint32_t disk = u16(h + 34);
  e.local_offset = u32(h + 42);
  const std::uint64_t variable = std::uint64_t{name_size} + extra_size + comment_size;
  if (!fits(offset + kCentralSize, variable, end))
    file.fail("damaged zip archive: its " + which + " runs past the end of the central directory");
  std::vector<unsigned char> v(std::size_t{name_size} + extra_size);  // at most 128 KiB
  file.read(offset + kCentralSize, v.data(), v.size());
  e.name.assign(reinterpret_cast<const char*>(v.data()), name_size);
  offset += kCentralSize + variable;
  const std::string record = "record '" + printable(e.name) + "'";

  // Saturated fields are in the ZIP64 extra field, in this order, only those saturated.
  const bool big_u = e.uncompressed == kSaturated32, big_c = e.compressed == kSaturated32;
  const bool big_o = e.local_offset == kSaturated32, big_d = disk == kSaturated16;
  if (big_u || big_c || big_o || big_d) {
    const unsigned char* x = v.data() + name_size;
    bool found = false;
    for (std::size_t q = 0; q + 4 <= extra_size && !found;) {
      const std::uint16_t id = u16(x + q), block = u16(x + q + 2);
      if (q + 4 + block > extra_size) file.fail(record + " has a malformed extra field (the file is damaged)");
      if (id == kZip64ExtraId) {
        const std::size_t need = 8 * (big_u + big_c + big_o) + 4 * big_d;
        if (block < need) file.fail(record + " has a short ZIP64 extra field (the file is damaged)");
        const unsigned char* p = x + q + 4;
        if (big_u) e.uncompressed = u64(p), p += 8;
        if (big_c) e.compressed = u64(p), p += 8;
        if (big_o) e.local_offset = u64(p), p += 8;
        if (big_d) disk = u32(p);
        found = true;
      }
      q += 4 + block;
    }
    if (!found) file.fail(record + " has ZIP64 sizes but no ZIP64 extra field (the file is damaged)");
  }
  if (disk != 0) file.fail(record + " starts on disk " + std::to_string(disk) + ": multi-disk archives are not supported");
  if (e.flags & kEncryptedFlags) file.fail(record + " is encrypted, not supported");
  if (e.flags & kPatchedFlag) file.fail(record + " holds patched data (flag bit 5), not supported");
  if (e.method == kStored) {
    if (e.compressed != e.uncompressed)
      file.fail(record + " is stored with a compressed size of " + std::to_string(e.compressed) +
                " bytes and an uncompressed size of " + std::to_string(e.uncompressed) + " (the file is damaged)");
  } else if (e.method != kDeflated) {
    file.fail(record + " uses compression method " + std::to_string(e.method) +
              "; only 0 (stored) and 8 (deflate) are supported");
  }
  return e;
}

// Checks the entry's local header against the central one and sets e.data_offset. File data
// ends where the central directory starts.
void check_local_header(const ArchiveFile& file, const Directory& d, Entry& e) {
  const std::string record = "record '" + printable(e.name) + "'";
  if (!fits(e.local_offset, kLocalSize, d.offset))
    file.fail(record + ": its local header (offset " + std::to_string(e.local_offset) +
              ") lies outside the file's data, which ends at the central directory (offset " +
              std::to_string(d.offset) + ")");
  unsigned char h[kLocalSize];
  file.read(e.local_offset, h, sizeof h);
  if (u32(h) != kLocalSignature)
    file.fail(record + ": no local header signature at offset " + std::to_string(e.local_offset) +
              " (the file is damaged)");
  const std::uint16_t method = u16(h + 8), name_size = u16(h + 26), extra_size = u16(h + 28);
  if (!fits(e.local_offset + kLocalSize, std::uint64_t{name_size} + extra_size, d.offset))
    file.fail(record + ": its local header runs past the start of the central directory (the file is damaged)");
  std::string name(name_size, '\0');
  file.read(e.local_offset + kLocalSize, name.data(), name.size());
  if (name != e.name)
    file.fail(record + " is named '" + printable(name) + "' in its local header (the file is damaged)");
  if (method != e.method)
    file.fail(record + " has compression method " + std::to_string(method) + " in its local header and " +
              std::to_string(e.method) + " in the central directory (the file is damaged)");
  e.data_offset = e.local_offset + kLocalSize + name_size + extra_size;
  if (!fits(e.data_offset, e.compressed, d.offset))
    file.fail(record + ": its data (offset " + std::to_string(e.data_offset) + ", " + std::to_string(e.compressed) +
              " bytes) lies outside the file's data, which ends at the central directory (offset " +
              std::to_string(d.offset) + ")");
}

// Hands the entry's uncompressed data to sink(bytes, n) in pieces, inflating a deflated entry;
// checks that a deflate stream ends exactly at the compressed size and yields exactly the
// uncompressed size.
template <typename Sink>
void read_data(const ArchiveFile& file, const Entry& e, std::vector<unsigned char>& in, std::vector<unsigned char>& out,
               Sink&& sink) {
  std::uint64_t offset = e.data_offset, left = e.compressed;
  if (e.method == kStored) {
    while (left > 0) {
      const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(left, in.size()));
      file.read(offset, in.data(), n);
      sink(in.data(), n);
      offset += n;
      left -= n;
    }
    return;
  }
  const std::string record = "record '" + printable(e.name) + "'";
  z_stream z{};
  if (inflateInit2(&z, -MAX_WBITS) != Z_OK) throw std::runtime_error("zlib: inflateInit2 failed");
  struct End {
    z_stream& z;
    ~End() { inflateEnd(&z); }
  } end{z};
  out.resize(kChunk);
  std::uint64_t produced = 0;
  int rc = Z_OK;
  while (rc != Z_STREAM_END) {
    if (z.avail_in == 0) {
      if (left == 0) file.fail(record + ": its deflate stream is cut short (the file is damaged)");
      const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(left, in.size()));
      file.read(offset, in.data(), n);
      offset += n;
      left -= n;
      z.next_in = in.data();
      z.avail_in = static_cast<uInt>(n);
    }
    z.next_out = out.data();
    z.avail_out = static_cast<uInt>(out.size());
    rc = inflate(&z, Z_NO_FLUSH);
    if (rc == Z_MEM_ERROR) throw std::bad_alloc();
    if (rc != Z_OK && rc != Z_STREAM_END && !(rc == Z_BUF_ERROR && z.avail_in == 0))
      file.fail(record + ": its deflate data is damaged (zlib: " + (z.msg ? z.msg : "error " + std::to_string(rc)) + ")");
    const std::size_t got = out.size() - z.avail_out;
    if (got > e.uncompressed - produced)
      file.fail(record + " inflates to more than its recorded " + std::to_string(e.uncompressed) +
                " bytes (the file is damaged)");
    sink(out.data(), got);
    produced += got;
  }
  if (z.avail_in != 0 || left != 0)
    file.fail(record + ": its deflate stream ends before its recorded " + std::to_string(e.compressed) +
              " bytes (the file is damaged)");
  if (produced != e.uncompressed)
    file.fail(record + " inflates to " + std::to_string(produced) + " bytes, not its recorded " +
              std::to_string(e.uncompressed) + " (the file is damaged)");
}

// ASCII case-insensitive equality: how libtorch's zip reader (miniz, without its case-sensitive
// flag) finds a record by name.
bool same_name(const std::string& a, const std::string& b) {
  const auto lower = [](char c) { return c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c; };
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (lower(a[i]) != lower(b[i])) return false;
  return true;
}

// The archive's entries, each checked as check_zip_archive documents.
std::vector<Entry> checked_entries(const ArchiveFile& file) {
  const Directory d = find_directory(file);
  // Every header first (cheap), then the data.
  std::vector<Entry> entries;
  std::uint64_t offset = d.offset;
  for (std::uint64_t i = 0; i < d.entries; ++i) {
    entries.push_back(read_entry(file, d, i, offset));
    check_local_header(file, d, entries.back());
  }
  if (offset != d.offset + d.size)
    file.fail("damaged zip archive: its central directory holds " + std::to_string(d.offset + d.size - offset) +
              " bytes more than its " + std::to_string(d.entries) + " entries");
  // No two entries (local header and data) share bytes.
  std::vector<const Entry*> order;
  for (const auto& e : entries) order.push_back(&e);
  std::sort(order.begin(), order.end(),
            [](const Entry* a, const Entry* b) { return a->local_offset < b->local_offset; });
  for (std::size_t k = 1; k < order.size(); ++k) {
    const Entry& a = *order[k - 1];
    if (order[k]->local_offset < a.data_offset + a.compressed)
      file.fail("damaged zip archive: records '" + printable(a.name) + "' and '" + printable(order[k]->name) +
                "' overlap");
  }
  std::vector<unsigned char> in(kChunk), out;
  for (const auto& e : entries) {
    uLong crc = crc32(0L, Z_NULL, 0);
    read_data(file, e, in, out,
              [&](const unsigned char* p, std::size_t n) { crc = crc32(crc, p, static_cast<uInt>(n)); });
    if (static_cast<std::uint32_t>(crc) != e.crc)
      file.fail("record '" + printable(e.name) + "' fails its CRC-32 check (the file is damaged)");
  }
  return entries;
}

}  // namespace

void check_zip_archive(const std::filesystem::path& path) {
  const ArchiveFile file(path);
  checked_entries(file);
}

void check_torch_archive(const std::filesystem::path& path, std::uint64_t min_version, std::uint64_t max_version) {
  const ArchiveFile file(path);
  const std::vector<Entry> entries = checked_entries(file);
  const std::string expected = "; expected a PyTorch archive (its records in one folder, with a version record)";
  if (entries.empty()) file.fail("a zip archive with no records" + expected);
  const std::size_t slash = entries.front().name.find('/');
  if (slash == std::string::npos)
    file.fail("its first record '" + printable(entries.front().name) + "' is not in a folder" + expected);
  const std::string folder = entries.front().name.substr(0, slash + 1);
  // The reader takes <folder>.data/version when there is one, else <folder>version.
  std::vector<const Entry*> versions;
  for (const char* name : {".data/version", "version"}) {
    for (const auto& e : entries)
      if (same_name(e.name, folder + name)) versions.push_back(&e);
    if (!versions.empty()) break;
  }
  if (versions.empty())
    file.fail("no version record ('" + printable(folder) + ".data/version' or '" + printable(folder) + "version')" +
              expected);
  std::vector<unsigned char> in(kChunk), out;
  for (const Entry* e : versions) {
    const std::string record = "record '" + printable(e->name) + "'";
    if (e->uncompressed > 64)
      file.fail(record + " holds " + std::to_string(e->uncompressed) + " bytes; expected the archive's format version");
    std::string text;
    read_data(file, *e, in, out,
              [&](const unsigned char* p, std::size_t n) { text.append(reinterpret_cast<const char*>(p), n); });
    // Leading white space, then the decimal digits (what follows them is ignored, as the reader does).
    const std::size_t first = std::min(text.find_first_not_of(" \t\n\v\f\r"), text.size());
    std::uint64_t version = 0;
    const std::errc error = std::from_chars(text.data() + first, text.data() + text.size(), version).ec;
    const bool digits = error != std::errc::invalid_argument, too_big = error == std::errc::result_out_of_range;
    const std::string range = std::to_string(min_version) + " to " + std::to_string(max_version);
    if (!digits)
      file.fail(record + " holds '" + printable(text) + "'; expected the archive's format version, a number from " +
                range);
    if (too_big || version < min_version || version > max_version)
      file.fail(record + ": format version " + (too_big ? printable(text.substr(0, 40)) : std::to_string(version)) +
                "; this libtorch reads versions " + range);
  }
}

}  // namespace vc3d
