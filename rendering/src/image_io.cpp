#include "vc3d/rendering/image_io.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <unordered_map>
#include <stdexcept>
#include <string>

#include <gif_lib.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vc3d/common/atomic_file.h"
#include "vc3d/common/check.h"

namespace vc3d::rendering {
namespace {

// (H, W, C) float in [0, 1] -> contiguous uint8 (H, W, C).
torch::Tensor to_bytes(const torch::Tensor& image) {
  return (image.detach().to(torch::kCPU, torch::kDouble).clamp(0.0, 1.0) * 255.0)
      .round()
      .to(torch::kUInt8)
      .contiguous();
}

std::string gif_error(const std::string& what, const std::filesystem::path& path, int code) {
  return what + " '" + path.string() + "': " +
         (GifErrorString(code) ? GifErrorString(code) : "unknown giflib error");
}

// Median-cut palette of at most 256 colours at full 8-bit precision (Heckbert 1982), returning the
// palette and each pixel's index. Written here because giflib's GifQuantizeBuffer works on 5 bits
// per channel, which darkens colours by up to 7 levels and bands smooth shading visibly.
void median_cut(const std::uint8_t* rgb, std::size_t n, std::vector<GifColorType>& palette,
                std::vector<GifByteType>& indices) {
  std::unordered_map<std::uint32_t, std::uint32_t> histogram;
  for (std::size_t i = 0; i < n; ++i) {
    ++histogram[(std::uint32_t(rgb[3 * i]) << 16) | (std::uint32_t(rgb[3 * i + 1]) << 8) | rgb[3 * i + 2]];
  }
  struct Entry {
    std::array<std::uint8_t, 3> c;
    std::uint32_t count;
  };
  std::vector<Entry> colors;
  colors.reserve(histogram.size());
  for (const auto& [key, count] : histogram) {
    colors.push_back({{std::uint8_t(key >> 16), std::uint8_t(key >> 8), std::uint8_t(key)}, count});
  }
  struct Box {
    std::size_t begin, end;
  };
  std::vector<Box> boxes{{0, colors.size()}};
  while (boxes.size() < 256) {
    int best = -1, best_channel = 0, best_range = 0;
    for (std::size_t b = 0; b < boxes.size(); ++b) {
      if (boxes[b].end - boxes[b].begin < 2) continue;
      for (int ch = 0; ch < 3; ++ch) {
        int lo = 255, hi = 0;
        for (std::size_t i = boxes[b].begin; i < boxes[b].end; ++i) {
          lo = std::min<int>(lo, colors[i].c[ch]);
          hi = std::max<int>(hi, colors[i].c[ch]);
        }
        if (hi - lo > best_range) {
          best = int(b);
          best_channel = ch;
          best_range = hi - lo;
        }
      }
    }
    if (best < 0) break;  // every box holds a single colour
    Box& box = boxes[std::size_t(best)];
    std::sort(colors.begin() + std::ptrdiff_t(box.begin), colors.begin() + std::ptrdiff_t(box.end),
              [&](const Entry& a, const Entry& b) { return a.c[best_channel] < b.c[best_channel]; });
    std::uint64_t total = 0, running = 0;
    for (std::size_t i = box.begin; i < box.end; ++i) total += colors[i].count;
    std::size_t split = box.begin + 1;
    for (std::size_t i = box.begin; i + 1 < box.end; ++i) {
      running += colors[i].count;
      split = i + 1;
      if (2 * running >= total) break;
    }
    const Box upper{split, box.end};
    box.end = split;
    boxes.push_back(upper);
  }
  palette.assign(256, GifColorType{0, 0, 0});
  std::unordered_map<std::uint32_t, GifByteType> index_of;
  index_of.reserve(colors.size());
  for (std::size_t b = 0; b < boxes.size(); ++b) {
    double sum[3] = {0, 0, 0}, weight = 0;
    for (std::size_t i = boxes[b].begin; i < boxes[b].end; ++i) {
      for (int ch = 0; ch < 3; ++ch) sum[ch] += double(colors[i].c[ch]) * colors[i].count;
      weight += colors[i].count;
      index_of[(std::uint32_t(colors[i].c[0]) << 16) | (std::uint32_t(colors[i].c[1]) << 8) |
               colors[i].c[2]] = GifByteType(b);
    }
    palette[b] = GifColorType{GifByteType(std::lround(sum[0] / weight)),
                              GifByteType(std::lround(sum[1] / weight)),
                              GifByteType(std::lround(sum[2] / weight))};
  }
  indices.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    indices[i] = index_of[(std::uint32_t(rgb[3 * i]) << 16) | (std::uint32_t(rgb[3 * i + 1]) << 8) | rgb[3 * i + 2]];
  }
}

}  // namespace

torch::Tensor read_image(const std::filesystem::path& path) {
  if (!std::filesystem::is_regular_file(path)) {
    throw std::runtime_error("read_image: no such file '" + path.string() + "'");
  }
  cv::Mat mat = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (mat.empty()) throw std::runtime_error("read_image: cannot decode '" + path.string() + "'");
  const int channels = mat.channels();
  if (channels == 3) cv::cvtColor(mat, mat, cv::COLOR_BGR2RGB);
  if (channels == 4) cv::cvtColor(mat, mat, cv::COLOR_BGRA2RGBA);
  double scale;
  switch (mat.depth()) {
    case CV_8U: scale = 1.0 / 255.0; break;
    case CV_16U: scale = 1.0 / 65535.0; break;
    case CV_32F: scale = 1.0; break;
    default:
      throw std::runtime_error("read_image: unsupported pixel depth in '" + path.string() + "'");
  }
  cv::Mat f;
  mat.convertTo(f, CV_32F, scale);
  torch::Tensor t = torch::from_blob(f.data, {f.rows, f.cols, channels}, torch::kFloat).clone();
  return t;
}

void write_png(const std::filesystem::path& path, const torch::Tensor& image) {
  if (!image.defined() || !(image.dim() == 2 || image.dim() == 3) ||
      (image.dim() == 3 && image.size(2) != 1 && image.size(2) != 3 && image.size(2) != 4) ||
      image.numel() == 0) {
    throw std::invalid_argument("write_png: image must be (H, W), (H, W, 1), (H, W, 3) or (H, W, 4), "
                                "got " + (image.defined() ? c10::str(image.sizes()) : std::string("undefined")));
  }
  if (!image.is_floating_point()) {
    throw std::invalid_argument("write_png: image must be floating point in [0, 1]");
  }
  const torch::Tensor bytes = to_bytes(image.dim() == 2 ? image.unsqueeze(-1) : image);
  const int H = int(bytes.size(0)), W = int(bytes.size(1)), C = int(bytes.size(2));
  cv::Mat mat(H, W, CV_8UC(C), bytes.data_ptr<std::uint8_t>());
  cv::Mat out;
  if (C == 3) cv::cvtColor(mat, out, cv::COLOR_RGB2BGR);
  else if (C == 4) cv::cvtColor(mat, out, cv::COLOR_RGBA2BGRA);
  else out = mat;
  write_atomically(path, [&](const std::filesystem::path& tmp) {
    if (!cv::imwrite(tmp.string(), out)) {
      throw std::runtime_error("write_png: cannot write '" + path.string() + "'");
    }
  });
}

void write_gif(const std::filesystem::path& path, const std::vector<torch::Tensor>& frames,
               const GifOptions& options) {
  if (frames.empty()) throw std::invalid_argument("write_gif: no frames");
  common::require(options.delay_cs >= 1 && options.delay_cs <= 65535, "GifOptions.delay_cs",
                  options.delay_cs, "in [1, 65535]");
  common::require(options.loop_count >= 0 && options.loop_count <= 65535, "GifOptions.loop_count",
                  options.loop_count, "in [0, 65535]");
  const auto H = frames[0].defined() && frames[0].dim() == 3 ? frames[0].size(0) : -1;
  const auto W = frames[0].defined() && frames[0].dim() == 3 ? frames[0].size(1) : -1;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const auto& f = frames[i];
    if (!f.defined() || f.dim() != 3 || f.size(2) != 3 || f.size(0) != H || f.size(1) != W ||
        H <= 0 || W <= 0 || H > 65535 || W > 65535 || !f.is_floating_point()) {
      throw std::invalid_argument(
          "write_gif: frame " + std::to_string(i) + " must be a floating (H, W, 3) image like frame 0, got " +
          (f.defined() ? c10::str(f.sizes()) : std::string("undefined")));
    }
  }
  write_atomically(path, [&](const std::filesystem::path& tmp) {
    int error = 0;
    GifFileType* gif = EGifOpenFileName(tmp.c_str(), false, &error);
    if (!gif) throw std::runtime_error(gif_error("write_gif: cannot open", path, error));
    // Closes the file on every exit path; a throw below discards the temporary.
    std::unique_ptr<GifFileType, void (*)(GifFileType*)> guard(gif, [](GifFileType* g) {
      int e = 0;
      if (g) EGifCloseFile(g, &e);
    });
    auto check = [&](int rc, const char* what) {
      if (rc != GIF_OK) throw std::runtime_error(gif_error(what, path, gif->Error));
    };
    EGifSetGifVersion(gif, true);
    check(EGifPutScreenDesc(gif, int(W), int(H), 8, 0, nullptr), "write_gif: screen descriptor");
    // NETSCAPE2.0 application extension: loop count.
    check(EGifPutExtensionLeader(gif, APPLICATION_EXT_FUNC_CODE), "write_gif: loop extension");
    check(EGifPutExtensionBlock(gif, 11, "NETSCAPE2.0"), "write_gif: loop extension");
    const unsigned char loop[3] = {1, static_cast<unsigned char>(options.loop_count & 0xff),
                                   static_cast<unsigned char>((options.loop_count >> 8) & 0xff)};
    check(EGifPutExtensionBlock(gif, 3, loop), "write_gif: loop extension");
    check(EGifPutExtensionTrailer(gif), "write_gif: loop extension");

    const std::size_t n = std::size_t(H) * std::size_t(W);
    std::vector<GifColorType> palette;
    std::vector<GifByteType> indices;
    for (const auto& frame : frames) {
      const torch::Tensor bytes = to_bytes(frame);
      median_cut(bytes.data_ptr<std::uint8_t>(), n, palette, indices);
      ColorMapObject* map = GifMakeMapObject(256, palette.data());
      if (!map) throw std::runtime_error("write_gif: out of memory");
      std::unique_ptr<ColorMapObject, void (*)(ColorMapObject*)> map_guard(map, GifFreeMapObject);
      // Graphics control: no transparency, disposal "do not dispose", delay in 1/100 s.
      const unsigned char gce[4] = {0x04, static_cast<unsigned char>(options.delay_cs & 0xff),
                                    static_cast<unsigned char>((options.delay_cs >> 8) & 0xff), 0};
      check(EGifPutExtension(gif, GRAPHICS_EXT_FUNC_CODE, 4, gce), "write_gif: frame delay");
      check(EGifPutImageDesc(gif, 0, 0, int(W), int(H), false, map), "write_gif: image descriptor");
      for (std::int64_t row = 0; row < H; ++row) {
        check(EGifPutLine(gif, indices.data() + row * W, int(W)), "write_gif: pixel data");
      }
    }
    GifFileType* raw = guard.release();
    if (EGifCloseFile(raw, &error) != GIF_OK) {
      throw std::runtime_error(gif_error("write_gif: cannot finish", path, error));
    }
    // giflib creates its file with mode 0600; give it the usual rw-r--r--.
    std::error_code ec;
    std::filesystem::permissions(tmp,
                                 std::filesystem::perms::owner_read | std::filesystem::perms::owner_write |
                                     std::filesystem::perms::group_read | std::filesystem::perms::others_read,
                                 ec);
  });
}

std::vector<torch::Tensor> read_gif(const std::filesystem::path& path) {
  int error = 0;
  GifFileType* gif = DGifOpenFileName(path.c_str(), &error);
  if (!gif) throw std::runtime_error(gif_error("read_gif: cannot open", path, error));
  std::unique_ptr<GifFileType, void (*)(GifFileType*)> guard(gif, [](GifFileType* g) {
    int e = 0;
    DGifCloseFile(g, &e);
  });
  if (DGifSlurp(gif) != GIF_OK) throw std::runtime_error(gif_error("read_gif: cannot decode", path, gif->Error));
  const int W = gif->SWidth, H = gif->SHeight;
  std::vector<float> canvas(std::size_t(W) * H * 3, 0.0f);
  std::vector<torch::Tensor> frames;
  for (int k = 0; k < gif->ImageCount; ++k) {
    const SavedImage& image = gif->SavedImages[k];
    const GifImageDesc& desc = image.ImageDesc;
    const ColorMapObject* map = desc.ColorMap ? desc.ColorMap : gif->SColorMap;
    if (!map) throw std::runtime_error("read_gif: frame without a colour map in '" + path.string() + "'");
    GraphicsControlBlock gcb{};
    gcb.TransparentColor = NO_TRANSPARENT_COLOR;
    DGifSavedExtensionToGCB(gif, k, &gcb);
    for (int y = 0; y < desc.Height; ++y) {
      for (int x = 0; x < desc.Width; ++x) {
        const int cx = desc.Left + x, cy = desc.Top + y;
        if (cx < 0 || cy < 0 || cx >= W || cy >= H) continue;
        const int index = image.RasterBits[std::size_t(y) * desc.Width + x];
        if (index == gcb.TransparentColor || index >= map->ColorCount) continue;
        float* px = &canvas[(std::size_t(cy) * W + cx) * 3];
        px[0] = map->Colors[index].Red / 255.0f;
        px[1] = map->Colors[index].Green / 255.0f;
        px[2] = map->Colors[index].Blue / 255.0f;
      }
    }
    frames.push_back(torch::from_blob(canvas.data(), {H, W, 3}, torch::kFloat).clone());
  }
  return frames;
}

}  // namespace vc3d::rendering
