#pragma once
// Opening a vc3d checkpoint, a libtorch archive: the one reader behind the NeRF trainer's, the
// points trainer's and the view fit's checkpoints. Header-only and private to the libraries
// (vc3d::common itself does not link libtorch).

#include <filesystem>
#include <stdexcept>
#include <string>

#include <c10/util/Exception.h>
#include <caffe2/serialize/versions.h>
#include <torch/serialize/input-archive.h>

#include "vc3d/common/input_error.h"
#include "vc3d/common/zip_archive_check.h"

namespace vc3d::detail {

/// The archive at `path`, once it is known to be a regular file, a sound zip archive laid out as
/// libtorch's reader demands (check_torch_archive: libtorch checks no CRC-32, can crash on damaged
/// TorchScript records and leaks when it refuses the layout) and to hold the string
/// `format` under `format_key`. Throws InputError "<path>: checkpoint not found", or
/// "<path>: not a readable <what> (<cause>)".
inline torch::serialize::InputArchive open_checkpoint_archive(const std::filesystem::path& path,
                                                              const std::string& format_key,
                                                              const std::string& format,
                                                              const std::string& what) {
  if (!std::filesystem::is_regular_file(path)) throw InputError(path.string() + ": checkpoint not found");
  check_torch_archive(path, caffe2::serialize::kMinSupportedFileFormatVersion,
                      caffe2::serialize::kMaxSupportedFileFormatVersion);
  torch::serialize::InputArchive ar;
  try {
    ar.load_from(path.string());
    c10::IValue value;
    ar.read(format_key, value);
    if (!value.isString() || value.toStringRef() != format) throw std::runtime_error("format");
  } catch (const std::exception& e) {
    throw InputError(path.string() + ": not a readable " + what + " (" + std::string(e.what()).substr(0, 120) + ")");
  }
  return ar;
}

}  // namespace vc3d::detail
