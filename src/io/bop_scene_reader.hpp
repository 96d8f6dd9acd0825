#pragma once
// Reading a BOP scene folder (the format: bop_format.hpp).
#include <filesystem>
#include <vector>

#include "io/bop_format.hpp"

namespace flowput {

namespace detail {
// One frame of an opened scene: everything but the images, and the image files (internal).
struct BopFrameRecord {
  BopFrame meta;  // everything but the images
  double depth_scale_mm = 1;
  std::filesystem::path depth, rgb, ir, instances, hand_mask;  // empty = none
};
}  // namespace detail

// A scene folder, opened for reading. open() reads and checks all the JSON files and that every
// listed frame has its image files; read_frame() decodes one frame's images. Immutable after
// open(): concurrent read_frame() calls are safe.
//
// Errors are InputError naming the file and the frame: a missing scene_camera.json, a JSON syntax
// error (with the parser's position), a frame of scene_gt.json absent from scene_camera.json or
// missing its depth image, a malformed key (cam_K without 9 numbers, a rotation that is no
// rotation), an image whose size differs from its camera's.
class BopScene {
 public:
  static BopScene open(const std::filesystem::path& dir);

  const BopSceneInfo& info() const { return info_; }
  const std::filesystem::path& dir() const { return dir_; }
  size_t num_frames() const { return frames_.size(); }
  std::vector<int> image_ids() const;
  // index in [0, num_frames()), in increasing image id.
  BopFrame read_frame(size_t index) const;

 private:
  using FrameRecord = detail::BopFrameRecord;
  std::filesystem::path dir_;
  BopSceneInfo info_;
  std::vector<FrameRecord> frames_;
};

}  // namespace flowput
