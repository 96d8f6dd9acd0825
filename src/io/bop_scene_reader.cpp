#include "io/bop_scene_reader.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include "core/error.hpp"
#include "io/bop_json.hpp"
#include "io/image_io.hpp"

namespace flowput {
namespace fs = std::filesystem;
using namespace flowput::bop;

namespace {

using FrameRecord = detail::BopFrameRecord;

// scene_camera.json, checked to be there (a scene whose recording was not finished says so).
fs::path camera_file(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw InputError(dir.string(), "scene folder not found");
  const fs::path cam_path = dir / kSceneCamera;
  if (!fs::is_regular_file(cam_path)) {
    std::string what = "missing: not a BOP scene folder";
    if (fs::exists(dir / (std::string(kSceneCamera) + ".part")))
      what += " (scene_camera.json.part is there: the recording was not finished)";
    throw InputError(cam_path.string(), what);
  }
  return cam_path;
}

// scene_camera.json: one record per frame; it defines which frames exist (in increasing id).
std::vector<FrameRecord> read_cameras(const fs::path& dir, const fs::path& cam_path, const CameraModel& depth_camera) {
  std::vector<FrameRecord> frames;
  const json cam_json = parse_file(cam_path);
  const bool has_depth_dir = fs::is_directory(dir / "depth");
  for (const auto& [id, rec] : frames_of(cam_json, cam_path)) {
    const Where w{cam_path, id};
    FrameRecord fr;
    BopFrame& m = fr.meta;
    m.image_id = id;
    const std::vector<double> K = numbers(*rec, "cam_K", 9, w);
    if (K[1] != 0 || K[3] != 0 || K[6] != 0 || K[7] != 0 || K[8] != 1)
      w.fail("\"cam_K\" must be [fx 0 cx 0 fy cy 0 0 1] (no skew)");
    m.camera = depth_camera;
    m.camera.fx = K[0];
    m.camera.cx = K[2];
    m.camera.fy = K[4];
    m.camera.cy = K[5];
    if (!(m.camera.fx > 0) || !(m.camera.fy > 0)) w.fail("\"cam_K\" focal lengths must be positive");
    if (rec->contains("depth_scale")) {
      fr.depth_scale_mm = number(*rec, "depth_scale", w);
      if (!(fr.depth_scale_mm > 0)) w.fail("\"depth_scale\" must be positive");
    } else if (has_depth_dir) {
      w.fail("missing key \"depth_scale\" (needed to read depth/)");
    }
    if (rec->contains("cam_R_w2c") || rec->contains("cam_t_w2c")) m.T_camera_world = bop_pose(*rec, "cam_R_w2c", "cam_t_w2c", w);
    m.timestamp_s = optional_value<double>(*rec, "flowput_timestamp_s", std::nan(""), w);
    frames.push_back(std::move(fr));
  }
  return frames;
}

// The record of frame `id`, which `file` lists: an error when scene_camera.json does not.
FrameRecord& record_of(std::vector<FrameRecord>& frames, int id, const fs::path& file) {
  const auto it = std::lower_bound(frames.begin(), frames.end(), id, [](const FrameRecord& r, int v) { return r.meta.image_id < v; });
  if (it == frames.end() || it->meta.image_id != id) Where{file, id}.fail("frame is not listed in scene_camera.json");
  return *it;
}

// scene_gt.json (when there): the objects of each frame. Returns the ids of the frames it lists.
std::set<int> read_gt(const fs::path& gt_path, std::vector<FrameRecord>& frames) {
  std::set<int> listed_in_gt;
  if (!fs::is_regular_file(gt_path)) return listed_in_gt;
  const json j = parse_file(gt_path);
  for (const auto& [id, rec] : frames_of(j, gt_path)) {
    FrameRecord& fr = record_of(frames, id, gt_path);
    listed_in_gt.insert(id);
    if (!rec->is_array()) Where{gt_path, id}.fail("expected an array of object annotations");
    for (size_t i = 0; i < rec->size(); ++i) {
      const Where w{gt_path, id, static_cast<int>(i)};
      const json& g = (*rec)[i];
      BopObjectGt gt;
      gt.obj_id = integer(g, "obj_id", w);
      gt.T_camera_object = bop_pose(g, "cam_R_m2c", "cam_t_m2c", w);
      gt.instance_id = optional_value<int>(g, "flowput_instance_id", 0, w);
      fr.meta.gt.push_back(gt);
    }
  }
  return listed_in_gt;
}

// scene_gt_info.json (when there): the visibility of each frame's objects, one per gt or none.
void read_gt_info(const fs::path& info_path, std::vector<FrameRecord>& frames) {
  if (!fs::is_regular_file(info_path)) return;
  const json j = parse_file(info_path);
  for (const auto& [id, rec] : frames_of(j, info_path)) {
    FrameRecord& fr = record_of(frames, id, info_path);
    if (!rec->is_array()) Where{info_path, id}.fail("expected an array");
    if (!rec->empty() && rec->size() != fr.meta.gt.size())
      Where{info_path, id}.fail(std::to_string(rec->size()) + " entries, but scene_gt.json has " +
                                std::to_string(fr.meta.gt.size()) + " objects for this frame");
    for (size_t i = 0; i < rec->size(); ++i) {
      const Where w{info_path, id, static_cast<int>(i)};
      const json& g = (*rec)[i];
      BopObjectInfo oi;
      const std::vector<double> bo = numbers(g, "bbox_obj", 4, w), bv = numbers(g, "bbox_visib", 4, w);
      for (size_t k = 0; k < 4; ++k) {
        oi.bbox_obj[k] = static_cast<int>(bo[k]);
        oi.bbox_visib[k] = static_cast<int>(bv[k]);
      }
      oi.px_count_all = integer(g, "px_count_all", w);
      oi.px_count_valid = integer(g, "px_count_valid", w);
      oi.px_count_visib = integer(g, "px_count_visib", w);
      oi.visib_fract = static_cast<float>(number(g, "visib_fract", w));
      fr.meta.gt_info.push_back(oi);
    }
  }
}

// flowput_touch_gt.json (when there): the fingertips near a surface in each frame.
void read_touch(const fs::path& touch_path, std::vector<FrameRecord>& frames) {
  if (!fs::is_regular_file(touch_path)) return;
  const json j = parse_file(touch_path);
  for (const auto& [id, rec] : frames_of(j, touch_path)) {
    FrameRecord& fr = record_of(frames, id, touch_path);
    if (!rec->is_array()) Where{touch_path, id}.fail("expected an array of contacts");
    for (size_t i = 0; i < rec->size(); ++i) {
      const Where w{touch_path, id, static_cast<int>(i)};
      const json& c = (*rec)[i];
      TouchContactGt t;
      t.hand = integer(c, "hand", w);
      t.finger = integer(c, "finger", w);
      t.touching = optional_value<bool>(c, "touching", false, w);
      t.distance = static_cast<float>(number(c, "distance_m", w));
      t.surface = optional_value<std::string>(c, "surface", "", w);
      t.instance_id = optional_value<int>(c, "instance_id", 0, w);
      t.triangle = optional_value<int>(c, "triangle", -1, w);
      t.region = optional_value<std::string>(c, "region", "", w);
      t.point_table = vector3(c, "point_table_m", 1.0, w);
      t.point_object = vector3(c, "point_object_m", 1.0, w);
      t.normal_table = vector3(c, "normal_table", 1.0, w);
      fr.meta.contacts.push_back(std::move(t));
    }
  }
}


// The frame's image in `folder`, or an empty path when the folder does not exist. When the
// folder exists, a missing file is an error if `required`.
fs::path find_image(const fs::path& dir, const char* folder, int id, bool required, std::initializer_list<const char*> exts,
                    const fs::path& listed_in) {
  const fs::path sub = dir / folder;
  if (!fs::is_directory(sub)) return {};
  for (const char* ext : exts) {
    const fs::path p = sub / image_name(id, ext);
    if (fs::is_regular_file(p)) return p;
  }
  if (required)
    Where{sub / image_name(id, *exts.begin()), id}.fail(std::string("image missing; the frame is listed in ") +
                                                        listed_in.filename().string());
  return {};
}

template <typename T>
void check_size(const Image<T>& img, int width, int height, const fs::path& file, int frame, const char* camera) {
  if (img.width != width || img.height != height)
    Where{file, frame}.fail("image is " + std::to_string(img.width) + "x" + std::to_string(img.height) + ", the " + camera +
                            " is " + std::to_string(width) + "x" + std::to_string(height));
}

// Image files: depth/, rgb/, ir/ all-or-nothing; instances/, mask_hand/ per frame. A missing one
// names the file that lists its frame.
void find_images(const fs::path& dir, const std::set<int>& listed_in_gt, std::vector<FrameRecord>& frames) {
  const fs::path gt_path = dir / kSceneGt, cam_path = dir / kSceneCamera;
  for (FrameRecord& fr : frames) {
    const int id = fr.meta.image_id;
    const fs::path& listed = listed_in_gt.count(id) ? gt_path : cam_path;
    fr.depth = find_image(dir, "depth", id, true, {".png"}, listed);
    fr.rgb = find_image(dir, "rgb", id, true, {".png", ".jpg", ".jpeg"}, listed);
    fr.ir = find_image(dir, "ir", id, true, {".png"}, listed);
    fr.instances = find_image(dir, "instances", id, false, {".png"}, listed);
    fr.hand_mask = find_image(dir, "mask_hand", id, false, {".png"}, listed);
  }
}

// A plain BOP scene (no flowput_scene.json, or one that does not know its depth camera): the
// depth camera's size from the first frame's image (BOP's cam_K has none, and BOP assumes one
// image size a scene); without flowput_scene.json, its depth scale too, and the objects from the
// annotations, unnamed. Frames without a time get index / frame rate.
void complete_info(bool has_info, std::vector<FrameRecord>& frames, BopSceneInfo& info) {
  if (info.depth_camera.width == 0 && !frames.empty()) {
    const FrameRecord& f0 = frames.front();
    int w = 0, h = 0;
    if (!f0.depth.empty()) {
      const DepthImage d = read_depth_png(f0.depth.string(), f0.depth_scale_mm);
      w = d.width, h = d.height;
    } else if (!f0.rgb.empty()) {
      const ColorImage c = read_color(f0.rgb.string());
      w = c.width, h = c.height;
    }
    info.depth_camera = f0.meta.camera;
    info.depth_camera.width = w;
    info.depth_camera.height = h;
    if (!has_info) info.depth_scale_mm = f0.depth_scale_mm;
    for (FrameRecord& fr : frames) {
      fr.meta.camera.width = w;
      fr.meta.camera.height = h;
    }
  }
  if (!has_info) {
    std::set<int> ids;
    for (const FrameRecord& fr : frames)
      for (const BopObjectGt& g : fr.meta.gt) ids.insert(g.obj_id);
    for (int id : ids) info.objects.push_back({id, "", "", false});
  }
  for (size_t i = 0; i < frames.size(); ++i)
    if (std::isnan(frames[i].meta.timestamp_s)) frames[i].meta.timestamp_s = static_cast<double>(i) / info.frame_rate_hz;
}

}  // namespace

BopScene BopScene::open(const fs::path& dir) {
  const fs::path cam_path = camera_file(dir);
  BopScene s;
  s.dir_ = dir;
  const bool has_info = fs::is_regular_file(dir / kSceneInfo);
  if (has_info) s.info_ = info_from_json(parse_file(dir / kSceneInfo), Where{dir / kSceneInfo});
  s.frames_ = read_cameras(dir, cam_path, s.info_.depth_camera);
  const std::set<int> listed_in_gt = read_gt(dir / kSceneGt, s.frames_);
  read_gt_info(dir / kSceneGtInfo, s.frames_);
  read_touch(dir / kTouchGt, s.frames_);
  find_images(dir, listed_in_gt, s.frames_);
  complete_info(has_info, s.frames_, s.info_);
  return s;
}

std::vector<int> BopScene::image_ids() const {
  std::vector<int> ids;
  ids.reserve(frames_.size());
  for (const FrameRecord& f : frames_) ids.push_back(f.meta.image_id);
  return ids;
}

BopFrame BopScene::read_frame(size_t index) const {
  if (index >= frames_.size())
    throw std::out_of_range("BopScene::read_frame: index " + std::to_string(index) + " of " + std::to_string(frames_.size()));
  const FrameRecord& fr = frames_[index];
  BopFrame f = fr.meta;
  const int id = f.image_id, w = f.camera.width, h = f.camera.height;
  // The image readers name the file; add the frame.
  auto in_frame = [&](auto&& read) {
    try {
      return read();
    } catch (const InputError& e) {
      throw InputError(e.where() + ", frame " + std::to_string(id), std::string(e.what()).substr(e.where().size() + 2));
    }
  };
  if (!fr.depth.empty()) {
    f.depth = in_frame([&] { return read_depth_png(fr.depth.string(), fr.depth_scale_mm); });
    check_size(f.depth, w, h, fr.depth, id, "depth camera");
  }
  if (!fr.rgb.empty()) {
    f.rgb = in_frame([&] { return read_color(fr.rgb.string()); });
    if (info_.color_camera)
      check_size(f.rgb, info_.color_camera->width, info_.color_camera->height, fr.rgb, id, "colour camera");
    else
      check_size(f.rgb, w, h, fr.rgb, id, "camera");
  }
  if (!fr.ir.empty()) {
    f.ir = in_frame([&] { return read_ir_png(fr.ir.string()); });
    check_size(f.ir, w, h, fr.ir, id, "depth camera");
  }
  if (!fr.instances.empty()) {
    f.instances = in_frame([&] { return read_label_png(fr.instances.string()); });
    check_size(f.instances, w, h, fr.instances, id, "depth camera");
  }
  if (!fr.hand_mask.empty()) {
    f.hand_mask = in_frame([&] { return read_mask_png(fr.hand_mask.string()); });
    check_size(f.hand_mask, w, h, fr.hand_mask, id, "depth camera");
  }
  return f;
}

}  // namespace flowput
