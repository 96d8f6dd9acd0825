#include "io/bop_scene_writer.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/bop_json.hpp"
#include "io/image_io.hpp"

namespace flowput {
namespace fs = std::filesystem;
using namespace flowput::bop;

// One per-frame JSON dict, appended record by record to "<name>.part" and renamed on close().
// commit() marks the end of a complete frame; rollback() cuts the file back to it (a frame that
// failed half-way, e.g. on a full disk, leaves no record).
struct BopSceneWriter::Stream {
  fs::path final_path, part_path;
  std::ofstream out;
  bool first = true;
  std::uintmax_t committed = 1;  // bytes up to the last complete frame ("{" before the first)
  bool committed_first = true;

  explicit Stream(fs::path path) : final_path(std::move(path)), part_path(final_path.string() + ".part") {
    out.open(part_path, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(part_path.string(), "cannot create the file");
    out << "{";
  }
  void add(int image_id, const json& record) {
    out << (first ? "\n" : ",\n") << "  \"" << image_id << "\": " << record.dump();
    out.flush();  // a crash loses at most the frame being written
    first = false;
    if (!out) throw InputError(part_path.string(), "write failed: " + std::string(std::strerror(errno)) + " (disk full?)");
  }
  void commit() {
    std::error_code ec;
    const std::uintmax_t size = fs::file_size(part_path, ec);  // add() flushed
    if (!ec) committed = size;
    committed_first = first;
  }
  void rollback() {
    out.close();
    out.clear();
    std::error_code ec;
    fs::resize_file(part_path, committed, ec);
    if (ec) throw InputError(part_path.string(), "cannot cut the failed frame off: " + ec.message());
    out.open(part_path, std::ios::binary | std::ios::app);
    if (!out) throw InputError(part_path.string(), "cannot reopen after cutting the failed frame off");
    first = committed_first;
  }
  void close() {
    out << "\n}\n";
    out.close();
    if (!out) throw InputError(part_path.string(), "write failed (disk full?)");
    std::error_code ec;
    fs::rename(part_path, final_path, ec);
    if (ec) throw InputError(final_path.string(), "cannot rename " + part_path.filename().string() + ": " + ec.message());
  }
};

BopSceneWriter::BopSceneWriter(fs::path dir, BopSceneInfo info) : dir_(std::move(dir)), info_(std::move(info)) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw InputError(dir_.string(), "cannot create the scene folder: " + ec.message());
  for (const char* name : {kSceneCamera, kSceneGt})
    if (fs::exists(dir_ / name) || fs::exists(dir_ / (std::string(name) + ".part")))
      throw InputError(dir_.string(), std::string("already holds a scene (") + name + "); remove it or choose another folder");
  if (!(info_.depth_scale_mm > 0)) throw std::invalid_argument("BopSceneWriter: depth_scale_mm must be positive");
  if (!(info_.frame_rate_hz > 0)) throw std::invalid_argument("BopSceneWriter: frame_rate_hz must be positive");
  for (const char* name : {kSceneCamera, kSceneGt, kSceneGtInfo, kTouchGt}) json_.push_back(std::make_unique<Stream>(dir_ / name));
}

BopSceneWriter::~BopSceneWriter() {
  if (finished_) return;
  try {
    finish();
  } catch (...) {
    // A destructor cannot report; the .part files stay behind as evidence.
  }
}

void BopSceneWriter::write(const BopFrame& f) {
  if (finished_) throw std::logic_error("BopSceneWriter::write after finish()");
  const std::string frame = "BopSceneWriter: frame " + std::to_string(f.image_id) + ": ";
  auto bad = [&](const std::string& what) { throw std::invalid_argument(frame + what); };
  if (f.image_id < 0) bad("image_id must be non-negative");
  if (frames_ > 0 && f.image_id <= last_id_) bad("image ids must increase (previous " + std::to_string(last_id_) + ")");
  f.camera.validate(frame + "camera");

  CameraModel& scene_cam = info_.depth_camera;
  if (scene_cam.width == 0) scene_cam = f.camera;
  const Distortion &a = f.camera.distortion, &b = scene_cam.distortion;
  if (f.camera.width != scene_cam.width || f.camera.height != scene_cam.height || a.k1 != b.k1 || a.k2 != b.k2 ||
      a.p1 != b.p1 || a.p2 != b.p2 || a.k3 != b.k3)
    bad("camera size or distortion differs from the scene's depth camera (BOP keeps only cam_K per frame)");

  if (frames_ == 0) {
    has_depth_ = !f.depth.empty();
    has_rgb_ = !f.rgb.empty();
    has_ir_ = !f.ir.empty();
  } else if (has_depth_ != !f.depth.empty() || has_rgb_ != !f.rgb.empty() || has_ir_ != !f.ir.empty()) {
    bad("depth, rgb and ir must be present in every frame or in none (as in the first frame)");
  }
  const int w = f.camera.width, h = f.camera.height;
  auto check = [&](int iw, int ih, bool present, const char* what, int cw, int ch) {
    if (present && (iw != cw || ih != ch))
      bad(std::string(what) + " is " + std::to_string(iw) + "x" + std::to_string(ih) + ", its camera " + std::to_string(cw) + "x" +
          std::to_string(ch));
  };
  check(f.depth.width, f.depth.height, !f.depth.empty(), "depth", w, h);
  check(f.ir.width, f.ir.height, !f.ir.empty(), "ir", w, h);
  check(f.instances.width, f.instances.height, !f.instances.empty(), "instances", w, h);
  check(f.hand_mask.width, f.hand_mask.height, !f.hand_mask.empty(), "hand_mask", w, h);
  const CameraModel& rgb_cam = info_.color_camera ? *info_.color_camera : f.camera;
  check(f.rgb.width, f.rgb.height, !f.rgb.empty(), "rgb", rgb_cam.width, rgb_cam.height);
  if (!f.gt_info.empty() && f.gt_info.size() != f.gt.size()) bad("gt_info must be empty or have one entry per gt");

  std::vector<fs::path> written;  // this frame's image files, removed if the frame fails
  try {
    write_files(f, written);
  } catch (const InputError& e) {
    // A full disk (or any failed write) loses this frame only: its images are removed and the
    // JSON records cut back to the frames before, which stay a complete scene for finish().
    std::error_code ec;
    for (const fs::path& p : written) fs::remove(p, ec);
    for (auto& s : json_) s->rollback();
    throw InputError(e.where(), std::string(e.what()).substr(e.where().size() + 2) + " (frame " + std::to_string(f.image_id) +
                                    " not recorded; the " + std::to_string(frames_) + " frames before it are kept)");
  }
  for (auto& s : json_) s->commit();
  last_id_ = f.image_id;
  ++frames_;
}

void BopSceneWriter::write_files(const BopFrame& f, std::vector<fs::path>& written) {
  const std::string name = image_name(f.image_id);
  auto path = [&](const char* folder) {
    const fs::path sub = dir_ / folder;
    std::error_code ec;
    fs::create_directories(sub, ec);
    if (ec) throw InputError(sub.string(), "cannot create the folder: " + ec.message());
    written.push_back(sub / name);
    return written.back().string();
  };
  if (!f.depth.empty()) write_depth_png(path("depth"), f.depth, info_.depth_scale_mm);
  if (!f.rgb.empty()) write_color_png(path("rgb"), f.rgb);
  if (!f.ir.empty()) write_ir_png(path("ir"), f.ir);
  if (!f.instances.empty()) write_label_png(path("instances"), f.instances);
  if (!f.hand_mask.empty()) write_mask_png(path("mask_hand"), f.hand_mask);

  json_[0]->add(f.image_id, camera_record(f, info_.depth_scale_mm));
  json_[1]->add(f.image_id, gt_record(f));
  json_[2]->add(f.image_id, gt_info_record(f));
  json_[3]->add(f.image_id, touch_record(f));
}

void BopSceneWriter::finish() {
  if (finished_) return;
  finished_ = true;
  write_file_atomically(dir_ / kSceneInfo, info_json(info_).dump(2) + "\n");
  // scene_camera.json last: its presence means the scene is complete.
  for (size_t i = json_.size(); i-- > 0;) json_[i]->close();
}

}  // namespace flowput
