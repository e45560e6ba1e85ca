#pragma once
// Posed photographs in the three layouts users have (docs/nerf.md, "Captures"), loaded into the
// Blender loader's BlenderSplit so that training, evaluation and rendering read one type:
//  - Blender: <root>/transforms_{train,val,test}.json (load_blender_split);
//  - nerfstudio: <root>/transforms.json, intrinsics fl_x fl_y cx cy w h and OpenCV distortion
//    k1 k2 k3 p1 p2 at the top level or per frame (a frame's own value wins), camera_angle_x
//    as a fallback for fl_x (instant-ngp's files), transform_matrix camera-to-world in OpenGL
//    camera axes (as Blender), file_path relative to <root>;
//  - COLMAP: <root>/sparse/0/ or <root>/sparse/ holding cameras, images, points3D (.bin or .txt,
//    colmap_model.h), images under <root>/images/ by the model's names;
//  - LLFF: <root>/poses_bounds.npy (the NeRF paper's real scenes), one row of 17 float64 per
//    image in sorted file order: a 3x5 camera-to-world [R | t | (H, W, focal)] with LLFF's
//    (down, right, back) camera axes, turned into OpenGL's as [col1, -col0, col2], then the
//    view's near and far depth bounds. Images from <root>/images/ or <root>/images_N/ (N the
//    downscale factor), the smallest folder whose photographs are at least the output size;
//    H, W and focal are scaled to the image actually read.
// Splits. nerfstudio: train_filenames / val_filenames / test_filenames when present; COLMAP:
// the names in <root>/test_images.txt (one a line) are the test split; otherwise, for all three,
// frames sorted by file name and every 8th (index 0, 8, 16, ...) is held out, the LLFF /
// mip-NeRF 360 convention. "val" is the test split unless val_filenames says otherwise.
//
// Intrinsics to vc3d's NDC (camera.h). Pixel intrinsics live in COLMAP's pixel frame (top-left
// image corner at (0, 0), +u right, +v down; nerfstudio uses the same), at the size the image is
// resized to (fx and cx scale by W_out / W_image, fy and cy by H_out / H_image):
//   fx_ndc = 2 fx / W,  fy_ndc = 2 fy / H,  px = 1 - 2 cx / W,  py = 1 - 2 cy / H,
// so a point at pixel (u, v) has NDC (1 - 2 u / W, 1 - 2 v / H): NDC +1 is the left and top
// image edge. A Blender-equivalent camera (fx = fy = 0.5 W / tan(camera_angle_x / 2),
// cx = W / 2, cy = H / 2) gives camera_from_blender's camera exactly.
//
// Distorted cameras (any of k1 k2 k3 p1 p2 non-zero) are undistorted once at load with OpenCV
// (initUndistortRectifyMap + bilinear remap, at the image's own size, into the pinhole camera of
// the same fx fy cx cy); output pixels whose source falls outside the photograph get the
// background colour.

#include <filesystem>
#include <optional>
#include <string>

#include <torch/types.h>

#include "vc3d/rendering/nerf/blender_dataset.h"
#include "vc3d/rendering/nerf/colmap_model.h"
#include "vc3d/rendering/nerf/scene_transform.h"

namespace vc3d::rendering::nerf {

/// The three layouts, in the order detect_capture_layout tries them.
enum class CaptureLayout { blender, nerfstudio, llff, colmap };

/// "blender", "nerfstudio", "llff" or "colmap".
std::string to_string(CaptureLayout layout);

/// The layout of `root`: transforms_train.json -> blender; transforms.json -> nerfstudio;
/// poses_bounds.npy -> llff; sparse/0/ or sparse/ holding cameras.bin or cameras.txt -> colmap. Throws vc3d::InputError
/// naming `root` and every file looked for when none is there.
CaptureLayout detect_capture_layout(const std::filesystem::path& root);

/// Options of load_capture_split().
struct CaptureOptions {
  BlenderOptions image;  // output size (each view is resized to it; its aspect ratio must match
                         // the photograph's within 1%), background, max_views
  int longest_side = 0;  // > 0: the output size instead of image.width x image.height: the
                         // photographs' aspect ratio with this longest side (in pixels; Blender
                         // renders are square: longest_side x longest_side)
  NormalizationOptions normalization;  // automatic: none for Blender; points when the COLMAP
                                       // model has points, else cameras
  std::optional<SceneTransform> transform;  // use this transform instead of fitting one (the
                                            // one a checkpoint saved)
  int holdout_every = 8;  // every n-th frame is a test frame when no split is given, >= 2
};

/// Throws std::invalid_argument naming the first bad field.
void validate(const CaptureOptions& options);

/// One split of a capture, in the field's frame.
struct CaptureSplit {
  BlenderSplit views;  // images (V, H, W, 3); camera_to_world (V, 4, 4) OpenGL axes in the
                       // field's frame; cameras with each view's own NDC intrinsics;
                       // camera_angle_x and focal_px those of the first view (horizontal)
  std::vector<PixelCamera> intrinsics;  // V pinhole cameras at the output size (distortion
                                        // removed), COLMAP's pixel frame
  SceneTransform transform;             // capture frame -> field frame (applied to the poses)
  CaptureLayout layout = CaptureLayout::blender;
  double near = 0, far = 0;  // field units: LLFF's nearest near and farthest far bound of the
                             // split's views (0 when the layout has no bounds)
  bool forward_facing = false;  // the split's cameras look one way (is_forward_facing)
  double aabb_scale = 0;  // instant-ngp's aabb_scale when its transforms.json gives one (else 0)
};

/// The transform load_capture_split applies to every split of `root` (options.transform when
/// set, else fitted on the training split's cameras, or all the COLMAP model's points), read
/// from the pose files alone (no image is opened). Throws as load_capture_split.
SceneTransform capture_scene_transform(const std::filesystem::path& root,
                                       const CaptureOptions& options);

/// Split `split` ("train", "val" or "test") of the capture in `root` (layout detected), resized,
/// composited on the background (RGBA images), undistorted, and moved into the field's frame by
/// capture_scene_transform. Throws vc3d::InputError naming the file for a missing or malformed
/// pose file or image, an unsupported camera model or distortion (fisheye), a split list naming
/// a frame that is not in the capture, an empty split, and image paths that leave `root`;
/// std::invalid_argument for bad options or an unknown split name.
CaptureSplit load_capture_split(const std::filesystem::path& root, const std::string& split,
                                const CaptureOptions& options);

/// The NDC camera (camera.h) of a pinhole `camera` (distortion ignored) whose camera-to-world
/// pose `c2w` (4, 4) or (3, 4) has OpenGL axes; float32 R and T.
PerspectiveCamera camera_from_pixels(const torch::Tensor& c2w, const PixelCamera& camera);

}  // namespace vc3d::rendering::nerf
