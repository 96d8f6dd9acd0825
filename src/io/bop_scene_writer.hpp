#pragma once
// Writing a BOP scene folder (the format: bop_format.hpp).
#include <filesystem>
#include <memory>
#include <vector>

#include "io/bop_format.hpp"

namespace flowput {

// Writes a scene frame by frame. Images go to disk in write(); the per-frame JSON records are
// appended at once to "<name>.part" files (flushed each frame) and renamed to their final names
// by finish(), so a long recording holds no per-frame state in memory, and a crashed one is
// recognisable (no scene_camera.json, only scene_camera.json.part, whose records are intact up to
// the last frame written).
//
// Not thread-safe; one writer per folder. The destructor finishes a scene that was not finished
// (swallowing errors: call finish() to see them).
class BopSceneWriter {
 public:
  // Creates dir (and its parents) if needed. Throws InputError when dir already holds a scene
  // or cannot be created.
  BopSceneWriter(std::filesystem::path dir, BopSceneInfo info);
  ~BopSceneWriter();
  BopSceneWriter(const BopSceneWriter&) = delete;
  BopSceneWriter& operator=(const BopSceneWriter&) = delete;

  // image_ids must increase strictly. Throws std::invalid_argument for a frame inconsistent with
  // the scene (id not increasing, a stream present in some frames only, gt_info size, camera
  // size or distortion differing from the scene's), InputError when a file cannot be written
  // (a full disk: the error names the file and the system's reason). A frame that fails is not
  // recorded at all (its images removed, its JSON records cut off); the frames before it stay a
  // complete scene, and later frames may still be written.
  void write(const BopFrame& frame);
  // Completes the JSON files and writes flowput_scene.json. Further write()s are an error.
  void finish();

  size_t frames_written() const { return frames_; }
  const std::filesystem::path& dir() const { return dir_; }

 private:
  struct Stream;
  void write_files(const BopFrame& frame, std::vector<std::filesystem::path>& written);
  std::filesystem::path dir_;
  BopSceneInfo info_;
  std::vector<std::unique_ptr<Stream>> json_;  // scene_camera, scene_gt, scene_gt_info, touch
  size_t frames_ = 0;
  int last_id_ = 0;
  bool has_depth_ = false, has_rgb_ = false, has_ir_ = false;
  bool finished_ = false;
};

}  // namespace flowput
