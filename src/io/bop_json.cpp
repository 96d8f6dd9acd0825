#include "io/bop_json.hpp"

#include <Eigen/LU>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "core/error.hpp"

namespace flowput::bop {
namespace fs = std::filesystem;

std::string image_name(int image_id, const char* ext) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06d%s", image_id, ext);
  return buf;
}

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

namespace {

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

}  // namespace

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

namespace {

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

}  // namespace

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

}  // namespace flowput::bop
