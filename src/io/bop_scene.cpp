#include "io/bop_scene.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/image_io.hpp"

namespace flowput {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

constexpr const char* kSceneCamera = "scene_camera.json";
constexpr const char* kSceneGt = "scene_gt.json";
constexpr const char* kSceneGtInfo = "scene_gt_info.json";
constexpr const char* kTouchGt = "flowput_touch_gt.json";
constexpr const char* kSceneInfo = "flowput_scene.json";

std::string image_name(int image_id, const char* ext = ".png") {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06d%s", image_id, ext);
  return buf;
}

// ---------------------------------------------------------------------------------------------
// Numbers on disk. A float is written as the shortest decimal that reads back as the same float,
// so files stay readable ("0.1", not "0.10000000149011612") and a round trip keeps float
// precision. Millimetre values are the metre value's shortest decimal with the exponent moved by
// three, i.e. the decimal shift happens in text, not in binary.

double shortest(float v) {
  char buf[64];
  const auto end = std::to_chars(buf, buf + sizeof buf, v).ptr;
  double d = 0;
  std::from_chars(buf, end, d);
  return d;
}

double metres_to_mm(float metres) {
  if (!std::isfinite(metres) || metres == 0) return static_cast<double>(metres) * 1000.0;
  char buf[64];
  const auto end = std::to_chars(buf, buf + sizeof buf, metres, std::chars_format::scientific).ptr;
  std::string s(buf, end);
  const size_t e = s.find('e');
  const int exponent = std::stoi(s.substr(e + 1)) + 3;
  s = s.substr(0, e) + "e" + std::to_string(exponent);
  double d = 0;
  std::from_chars(s.data(), s.data() + s.size(), d);
  return d;
}

json rotation_json(const Eigen::Matrix3f& R) {
  json a = json::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) a.push_back(shortest(R(r, c)));
  return a;
}

json vec_json(const Eigen::Vector3f& v, bool to_mm) {
  json a = json::array();
  for (int i = 0; i < 3; ++i) a.push_back(to_mm ? metres_to_mm(v[i]) : shortest(v[i]));
  return a;
}

json pose_json(const Pose& T) { return {{"R", rotation_json(T.linear())}, {"t_m", vec_json(T.translation(), false)}}; }

json camera_json(const CameraModel& c) {
  const Distortion& d = c.distortion;
  return {{"width", c.width}, {"height", c.height}, {"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx}, {"cy", c.cy},
          {"distortion", {{"k1", d.k1}, {"k2", d.k2}, {"p1", d.p1}, {"p2", d.p2}, {"k3", d.k3}}}};
}

json info_json(const BopSceneInfo& info) {
  json j = {{"format", "flowput_scene"},
            {"format_version", info.format_version},
            {"scenario", info.scenario},
            {"seed", info.seed},
            {"frame_rate_hz", info.frame_rate_hz},
            {"depth_scale_mm", info.depth_scale_mm},
            {"T_camera_table", pose_json(info.T_camera_table)}};
  if (info.depth_camera.width > 0) j["depth_camera"] = camera_json(info.depth_camera);  // unknown for an empty scene
  if (info.color_camera) {
    j["color_camera"] = camera_json(*info.color_camera);
    j["T_depth_color"] = pose_json(info.T_depth_color);
  }
  if (info.projector) {
    j["projector"] = camera_json(*info.projector);
    j["T_table_projector"] = pose_json(info.T_table_projector);
  }
  json objects = json::array();
  for (const BopObjectModel& o : info.objects)
    objects.push_back({{"obj_id", o.obj_id}, {"name", o.name}, {"model_file", o.model_file}, {"symmetric", o.symmetric}});
  j["objects"] = std::move(objects);
  return j;
}

json camera_record(const BopFrame& f, double depth_scale_mm) {
  const CameraModel& c = f.camera;
  return {{"cam_K", {c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0}},
          {"depth_scale", depth_scale_mm},
          {"cam_R_w2c", rotation_json(f.T_camera_world.linear())},
          {"cam_t_w2c", vec_json(f.T_camera_world.translation(), true)},
          {"flowput_timestamp_s", f.timestamp_s}};
}

json gt_record(const BopFrame& f) {
  json a = json::array();
  for (const BopObjectGt& g : f.gt)
    a.push_back({{"obj_id", g.obj_id},
                 {"cam_R_m2c", rotation_json(g.T_camera_object.linear())},
                 {"cam_t_m2c", vec_json(g.T_camera_object.translation(), true)},
                 {"flowput_instance_id", g.instance_id}});
  return a;
}

json gt_info_record(const BopFrame& f) {
  json a = json::array();
  for (const BopObjectInfo& i : f.gt_info)
    a.push_back({{"bbox_obj", i.bbox_obj},
                 {"bbox_visib", i.bbox_visib},
                 {"px_count_all", i.px_count_all},
                 {"px_count_valid", i.px_count_valid},
                 {"px_count_visib", i.px_count_visib},
                 {"visib_fract", shortest(i.visib_fract)}});
  return a;
}

json touch_record(const BopFrame& f) {
  json a = json::array();
  for (const TouchContactGt& c : f.contacts)
    a.push_back({{"hand", c.hand},
                 {"finger", c.finger},
                 {"touching", c.touching},
                 {"distance_m", shortest(c.distance)},
                 {"surface", c.surface},
                 {"instance_id", c.instance_id},
                 {"triangle", c.triangle},
                 {"region", c.region},
                 {"point_table_m", vec_json(c.point_table, false)},
                 {"point_object_m", vec_json(c.point_object, false)},
                 {"normal_table", vec_json(c.normal_table, false)}});
  return a;
}

// ---------------------------------------------------------------------------------------------
// Reading: every accessor knows where it is (file, frame, entry) so that errors can say so.

struct Where {
  fs::path file;
  int frame = -1;  // image id, -1 = not about one frame
  int entry = -1;  // index in the frame's list, -1 = none

  [[noreturn]] void fail(const std::string& what) const {
    std::string w = file.string();
    if (frame >= 0) w += ", frame " + std::to_string(frame);
    if (entry >= 0) w += ", entry " + std::to_string(entry);
    throw InputError(w, what);
  }
  Where at_entry(int i) const { return {file, frame, i}; }
};

json parse_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string(), "cannot open the file");
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    return json::parse(ss.str());
  } catch (const json::exception& e) {
    // e.what() carries the parser's position ("at line 3, column 17"); out_of_range: a number
    // beyond double.
    throw InputError(path.string(), std::string("JSON syntax error: ") + e.what());
  }
}

const json& member(const json& j, const char* key, const Where& w) {
  if (!j.is_object()) w.fail("expected a JSON object");
  const auto it = j.find(key);
  if (it == j.end()) w.fail(std::string("missing key \"") + key + "\"");
  return *it;
}

double number(const json& j, const char* key, const Where& w) {
  const json& v = member(j, key, w);
  if (!v.is_number()) w.fail(std::string("\"") + key + "\" must be a number");
  return v.get<double>();
}

int integer(const json& j, const char* key, const Where& w) {
  const json& v = member(j, key, w);
  if (!v.is_number_integer()) w.fail(std::string("\"") + key + "\" must be an integer");
  return v.get<int>();
}

template <typename T>
T optional_value(const json& j, const char* key, T fallback, const Where& w) {
  const auto it = j.find(key);
  if (it == j.end()) return fallback;
  try {
    return it->get<T>();
  } catch (const json::exception&) {
    w.fail(std::string("\"") + key + "\" has the wrong type");
  }
}

std::vector<double> numbers(const json& j, const char* key, size_t n, const Where& w) {
  const json& v = member(j, key, w);
  if (!v.is_array() || v.size() != n)
    w.fail(std::string("\"") + key + "\" must be an array of " + std::to_string(n) + " numbers, it has " +
           (v.is_array() ? std::to_string(v.size()) : std::string("no array")));
  std::vector<double> out;
  for (const json& x : v) {
    if (!x.is_number()) w.fail(std::string("\"") + key + "\" must hold numbers only");
    out.push_back(x.get<double>());
  }
  return out;
}

// 9 numbers, row-major, checked to be a rotation. The tolerance (1e-3) admits the 6–8 digits
// that BOP files store and rejects anything that is not a rotation at all.
Eigen::Matrix3f rotation(const json& j, const char* key, const Where& w) {
  const std::vector<double> v = numbers(j, key, 9, w);
  Eigen::Matrix3d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = v[static_cast<size_t>(3 * r + c)];
  const double det = R.determinant();
  const double ortho = (R.transpose() * R - Eigen::Matrix3d::Identity()).norm();
  if (!std::isfinite(det) || std::abs(det - 1) > 1e-3 || ortho > 1e-3)
    w.fail(std::string("\"") + key + "\" is not a rotation matrix (det = " + std::to_string(det) +
           ", |R^T R - I| = " + std::to_string(ortho) + ")");
  return R.cast<float>();
}

Eigen::Vector3f vector3(const json& j, const char* key, double scale, const Where& w) {
  const std::vector<double> v = numbers(j, key, 3, w);
  return Eigen::Vector3f(static_cast<float>(v[0] * scale), static_cast<float>(v[1] * scale), static_cast<float>(v[2] * scale));
}

// BOP's (R, t in mm) → Pose in metres. Dividing by 1000 (not multiplying by 0.001) keeps the
// shifted decimal written by metres_to_mm exact.
Pose bop_pose(const json& j, const char* R_key, const char* t_key, const Where& w) {
  const std::vector<double> t = numbers(j, t_key, 3, w);
  return make_pose(rotation(j, R_key, w), Eigen::Vector3f(static_cast<float>(t[0] / 1000.0), static_cast<float>(t[1] / 1000.0),
                                                          static_cast<float>(t[2] / 1000.0)));
}

Pose pose_from_json(const json& j, const Where& w) {
  return make_pose(rotation(j, "R", w), vector3(j, "t_m", 1.0, w));
}

CameraModel camera_from_json(const json& j, const Where& w) {
  CameraModel c;
  c.width = integer(j, "width", w);
  c.height = integer(j, "height", w);
  c.fx = number(j, "fx", w);
  c.fy = number(j, "fy", w);
  c.cx = number(j, "cx", w);
  c.cy = number(j, "cy", w);
  if (j.contains("distortion")) {
    const json& d = j["distortion"];
    c.distortion = {number(d, "k1", w), number(d, "k2", w), number(d, "p1", w), number(d, "p2", w), number(d, "k3", w)};
  }
  try {
    c.validate("camera");
  } catch (const std::invalid_argument& e) {
    w.fail(e.what());
  }
  return c;
}

BopSceneInfo info_from_json(const json& j, const Where& w) {
  BopSceneInfo info;
  if (!j.is_object()) w.fail("expected a JSON object");
  info.format_version = integer(j, "format_version", w);
  if (info.format_version < 1 || info.format_version > BopSceneInfo::kFormatVersion)
    w.fail("format_version " + std::to_string(info.format_version) + " is not supported (this build reads 1.." +
           std::to_string(BopSceneInfo::kFormatVersion) + ")");
  info.scenario = optional_value<std::string>(j, "scenario", "", w);
  info.seed = optional_value<std::uint64_t>(j, "seed", 0, w);
  info.frame_rate_hz = number(j, "frame_rate_hz", w);
  info.depth_scale_mm = number(j, "depth_scale_mm", w);
  if (!(info.frame_rate_hz > 0)) w.fail("\"frame_rate_hz\" must be positive");
  if (!(info.depth_scale_mm > 0)) w.fail("\"depth_scale_mm\" must be positive");
  if (j.contains("depth_camera")) info.depth_camera = camera_from_json(j["depth_camera"], w);
  // Optional: a recording from a real camera may not know its table (identity then: unknown).
  if (j.contains("T_camera_table")) info.T_camera_table = pose_from_json(j["T_camera_table"], w);
  if (j.contains("color_camera")) {
    info.color_camera = camera_from_json(j["color_camera"], w);
    info.T_depth_color = pose_from_json(member(j, "T_depth_color", w), w);
  }
  if (j.contains("projector")) {
    info.projector = camera_from_json(j["projector"], w);
    info.T_table_projector = pose_from_json(member(j, "T_table_projector", w), w);
  }
  const json& objects = member(j, "objects", w);
  if (!objects.is_array()) w.fail("\"objects\" must be an array");
  for (size_t i = 0; i < objects.size(); ++i) {
    const Where wi = w.at_entry(static_cast<int>(i));
    BopObjectModel o;
    o.obj_id = integer(objects[i], "obj_id", wi);
    o.name = optional_value<std::string>(objects[i], "name", "", wi);
    o.model_file = optional_value<std::string>(objects[i], "model_file", "", wi);
    o.symmetric = optional_value<bool>(objects[i], "symmetric", false, wi);
    info.objects.push_back(std::move(o));
  }
  return info;
}

// The per-frame dicts of BOP: keys are image ids as strings.
std::map<int, const json*> frames_of(const json& j, const fs::path& file) {
  const Where w{file};
  if (!j.is_object()) w.fail("expected a JSON object keyed by image id");
  std::map<int, const json*> out;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& key = it.key();
    int id = -1;
    const auto [end, ec] = std::from_chars(key.data(), key.data() + key.size(), id);
    if (ec != std::errc() || end != key.data() + key.size() || id < 0)
      w.fail("key \"" + key + "\" is not an image id (a non-negative integer)");
    out[id] = &it.value();
  }
  return out;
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

}  // namespace

const BopObjectModel* BopSceneInfo::find_object(int obj_id) const {
  for (const BopObjectModel& o : objects)
    if (o.obj_id == obj_id) return &o;
  return nullptr;
}

// =============================================================================================
// Writer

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

// =============================================================================================
// Reader

BopScene BopScene::open(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw InputError(dir.string(), "scene folder not found");
  BopScene s;
  s.dir_ = dir;

  const fs::path cam_path = dir / kSceneCamera;
  if (!fs::is_regular_file(cam_path)) {
    std::string what = "missing: not a BOP scene folder";
    if (fs::exists(dir / (std::string(kSceneCamera) + ".part")))
      what += " (scene_camera.json.part is there: the recording was not finished)";
    throw InputError(cam_path.string(), what);
  }
  const bool has_info = fs::is_regular_file(dir / kSceneInfo);
  if (has_info) s.info_ = info_from_json(parse_file(dir / kSceneInfo), Where{dir / kSceneInfo});

  // scene_camera.json: one record per frame; it defines which frames exist.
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
    m.camera = s.info_.depth_camera;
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
    s.frames_.push_back(std::move(fr));
  }
  auto record_of = [&](int id, const fs::path& file) -> FrameRecord& {
    const auto it = std::lower_bound(s.frames_.begin(), s.frames_.end(), id,
                                     [](const FrameRecord& r, int v) { return r.meta.image_id < v; });
    if (it == s.frames_.end() || it->meta.image_id != id) Where{file, id}.fail("frame is not listed in scene_camera.json");
    return *it;
  };

  std::set<int> listed_in_gt;
  const fs::path gt_path = dir / kSceneGt;
  if (fs::is_regular_file(gt_path)) {
    const json j = parse_file(gt_path);
    for (const auto& [id, rec] : frames_of(j, gt_path)) {
      FrameRecord& fr = record_of(id, gt_path);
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
  }

  const fs::path info_path = dir / kSceneGtInfo;
  if (fs::is_regular_file(info_path)) {
    const json j = parse_file(info_path);
    for (const auto& [id, rec] : frames_of(j, info_path)) {
      FrameRecord& fr = record_of(id, info_path);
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

  const fs::path touch_path = dir / kTouchGt;
  if (fs::is_regular_file(touch_path)) {
    const json j = parse_file(touch_path);
    for (const auto& [id, rec] : frames_of(j, touch_path)) {
      FrameRecord& fr = record_of(id, touch_path);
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

  // Image files: depth/, rgb/, ir/ all-or-nothing; instances/, mask_hand/ per frame.
  for (size_t i = 0; i < s.frames_.size(); ++i) {
    FrameRecord& fr = s.frames_[i];
    const int id = fr.meta.image_id;
    const fs::path& listed = listed_in_gt.count(id) ? gt_path : cam_path;
    fr.depth = find_image(dir, "depth", id, true, {".png"}, listed);
    fr.rgb = find_image(dir, "rgb", id, true, {".png", ".jpg", ".jpeg"}, listed);
    fr.ir = find_image(dir, "ir", id, true, {".png"}, listed);
    fr.instances = find_image(dir, "instances", id, false, {".png"}, listed);
    fr.hand_mask = find_image(dir, "mask_hand", id, false, {".png"}, listed);
  }

  if (s.info_.depth_camera.width == 0 && !s.frames_.empty()) {
    // A plain BOP scene: depth camera size from the first frame's image (BOP's cam_K has none,
    // and BOP assumes one image size a scene).
    const FrameRecord& f0 = s.frames_.front();
    int w = 0, h = 0;
    if (!f0.depth.empty()) {
      const DepthImage d = read_depth_png(f0.depth.string(), f0.depth_scale_mm);
      w = d.width, h = d.height;
    } else if (!f0.rgb.empty()) {
      const ColorImage c = read_color(f0.rgb.string());
      w = c.width, h = c.height;
    }
    s.info_.depth_camera = f0.meta.camera;
    s.info_.depth_camera.width = w;
    s.info_.depth_camera.height = h;
    if (!has_info) s.info_.depth_scale_mm = f0.depth_scale_mm;
    for (FrameRecord& fr : s.frames_) {
      fr.meta.camera.width = w;
      fr.meta.camera.height = h;
    }
  }
  if (!has_info) {
    // Objects from the annotations, unnamed.
    std::set<int> ids;
    for (const FrameRecord& fr : s.frames_)
      for (const BopObjectGt& g : fr.meta.gt) ids.insert(g.obj_id);
    for (int id : ids) s.info_.objects.push_back({id, "", "", false});
  }
  for (size_t i = 0; i < s.frames_.size(); ++i)
    if (std::isnan(s.frames_[i].meta.timestamp_s)) s.frames_[i].meta.timestamp_s = static_cast<double>(i) / s.info_.frame_rate_hz;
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
