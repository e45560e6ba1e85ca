#include "npy_matrix.h"

#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>

#include "vc3d/common/input_error.h"

namespace vc3d::rendering::nerf::detail {
namespace {

[[noreturn]] void fail(const std::string& what, const std::string& problem) {
  throw InputError(what + ": " + problem);
}

// The value text of `key` in a Python dict literal ("{'descr': '<f8', ...}"), or empty.
std::string dict_value(const std::string& header, const std::string& key) {
  const std::string quoted[2] = {"'" + key + "'", "\"" + key + "\""};
  for (const std::string& q : quoted) {
    const std::size_t at = header.find(q);
    if (at == std::string::npos) continue;
    std::size_t p = header.find(':', at + q.size());
    if (p == std::string::npos) return {};
    ++p;
    while (p < header.size() && header[p] == ' ') ++p;
    if (p >= header.size()) return {};
    if (header[p] == '(') {
      const std::size_t end = header.find(')', p);
      return end == std::string::npos ? std::string() : header.substr(p, end - p + 1);
    }
    if (header[p] == '\'' || header[p] == '"') {
      const std::size_t end = header.find(header[p], p + 1);
      return end == std::string::npos ? std::string() : header.substr(p + 1, end - p - 1);
    }
    std::size_t end = p;
    while (end < header.size() && header[end] != ',' && header[end] != '}') ++end;
    std::string v = header.substr(p, end - p);
    while (!v.empty() && v.back() == ' ') v.pop_back();
    return v;
  }
  return {};
}

}  // namespace

torch::Tensor parse_npy_matrix(const std::string& bytes, const std::string& what) {
  static const char kMagic[] = "\x93NUMPY";
  if (bytes.size() < 10 || std::memcmp(bytes.data(), kMagic, 6) != 0)
    fail(what, "not a .npy file (no \\x93NUMPY magic string)");
  const int major = static_cast<unsigned char>(bytes[6]);
  std::size_t header_len = 0, start = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(bytes[8]) | (std::size_t(static_cast<unsigned char>(bytes[9])) << 8);
    start = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) fail(what, "truncated in the header length");
    for (int k = 0; k < 4; ++k) header_len |= std::size_t(static_cast<unsigned char>(bytes[8 + k])) << (8 * k);
    start = 12;
  } else {
    fail(what, "format version " + std::to_string(major) + "; expected 1, 2 or 3");
  }
  if (header_len > bytes.size() - start) fail(what, "truncated in the header");
  const std::string header = bytes.substr(start, header_len);
  const std::string descr = dict_value(header, "descr");
  const std::string order = dict_value(header, "fortran_order");
  const std::string shape = dict_value(header, "shape");
  if (descr.empty() || order.empty() || shape.empty())
    fail(what, "header '" + header.substr(0, 120) + "' lacks descr, fortran_order or shape");
  int item = 0;
  if (descr == "<f8" || descr == "|f8" || descr == "=f8") item = 8;
  else if (descr == "<f4" || descr == "|f4" || descr == "=f4") item = 4;
  else fail(what, "dtype '" + descr.substr(0, 20) + "'; expected little-endian float64 ('<f8') or float32 ('<f4')");
  if (order != "False") fail(what, "fortran_order " + order.substr(0, 20) + "; expected False (C order)");
  // shape "(r, c)": exactly two non-negative integers.
  std::vector<long long> dims;
  {
    std::string inner = shape.substr(1, shape.size() - 2);
    std::stringstream s(inner);
    std::string part;
    while (std::getline(s, part, ',')) {
      const std::size_t a = part.find_first_not_of(' '), b = part.find_last_not_of(' ');
      if (a == std::string::npos) continue;
      const std::string digits = part.substr(a, b - a + 1);
      if (digits.empty() || digits.size() > 12 || digits.find_first_not_of("0123456789") != std::string::npos)
        fail(what, "shape " + shape.substr(0, 40) + "; expected (rows, columns) of non-negative integers");
      dims.push_back(std::stoll(digits));
    }
  }
  if (dims.size() != 2) fail(what, "shape " + shape.substr(0, 40) + " has " + std::to_string(dims.size()) +
                                       " dimensions; expected a 2-D array (rows, columns)");
  const std::size_t data = start + header_len;
  const long double needed = static_cast<long double>(dims[0]) * dims[1] * item;
  const std::size_t have = bytes.size() - data;
  if (needed != static_cast<long double>(have))
    fail(what, "shape (" + std::to_string(dims[0]) + ", " + std::to_string(dims[1]) + ") of " + std::to_string(item) +
                   "-byte floats needs " + std::to_string(static_cast<unsigned long long>(needed)) +
                   " bytes of data; the file holds " + std::to_string(have) + (needed > have ? " (truncated)" : ""));
  torch::Tensor out = torch::empty({dims[0], dims[1]}, item == 8 ? torch::kDouble : torch::kFloat);
  if (have > 0) std::memcpy(out.data_ptr(), bytes.data() + data, have);  // little endian machines
  return out.to(torch::kDouble);
}

torch::Tensor read_npy_matrix(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": missing or unreadable (expected a .npy file)");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parse_npy_matrix(bytes, path.string());
}

}  // namespace vc3d::rendering::nerf::detail
