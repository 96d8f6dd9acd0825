#pragma once
// The JSON side of a BOP scene folder (internal to the io module; the public interface is
// bop_scene.hpp): the folder's file names, FlowPut's records as BOP's JSON, and the checked
// reading of BOP's JSON back, every error naming the file, the frame and the entry.
//
// Numbers on disk: a float is written as the shortest decimal that reads back as the same float,
// so files stay readable ("0.1", not "0.10000000149011612") and a round trip keeps float
// precision. Millimetre values are the metre value's shortest decimal with the exponent moved by
// three, i.e. the decimal shift happens in text, not in binary.
#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "io/bop_format.hpp"

namespace flowput::bop {

using json = nlohmann::json;

inline constexpr const char* kSceneCamera = "scene_camera.json";
inline constexpr const char* kSceneGt = "scene_gt.json";
inline constexpr const char* kSceneGtInfo = "scene_gt_info.json";
inline constexpr const char* kTouchGt = "flowput_touch_gt.json";
inline constexpr const char* kSceneInfo = "flowput_scene.json";

// "%06d" and the extension: the image file of one frame in any image folder.
std::string image_name(int image_id, const char* ext = ".png");

// ---- Writing ----

double shortest(float v);           // the shortest decimal of v, as a double
double metres_to_mm(float metres);  // metres' shortest decimal × 1000, shifted in text

json info_json(const BopSceneInfo& info);                         // flowput_scene.json
json camera_record(const BopFrame& f, double depth_scale_mm);     // one frame of scene_camera.json
json gt_record(const BopFrame& f);                                // one frame of scene_gt.json
json gt_info_record(const BopFrame& f);                           // one frame of scene_gt_info.json
json touch_record(const BopFrame& f);                             // one frame of flowput_touch_gt.json

// ---- Reading: every accessor knows where it is (file, frame, entry) so that errors can say so ----

struct Where {
  std::filesystem::path file;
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

// The file parsed; InputError naming it when it cannot be opened or is not JSON (with the
// parser's position).
json parse_file(const std::filesystem::path& path);

// The checked accessors: a missing key or a wrong type is an InputError at `w`.
const json& member(const json& j, const char* key, const Where& w);
double number(const json& j, const char* key, const Where& w);
int integer(const json& j, const char* key, const Where& w);
std::vector<double> numbers(const json& j, const char* key, size_t n, const Where& w);  // exactly n
// The value at key, or fallback when the key is absent; InputError when it has the wrong type.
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

// 9 numbers, row-major, checked to be a rotation (to 1e-3: BOP files store 6–8 digits).
Eigen::Matrix3f rotation(const json& j, const char* key, const Where& w);
Eigen::Vector3f vector3(const json& j, const char* key, double scale, const Where& w);
// BOP's (R, t in mm) → Pose in metres.
Pose bop_pose(const json& j, const char* R_key, const char* t_key, const Where& w);
BopSceneInfo info_from_json(const json& j, const Where& w);  // flowput_scene.json
// The per-frame dicts of BOP: keys are image ids as strings.
std::map<int, const json*> frames_of(const json& j, const std::filesystem::path& file);

}  // namespace flowput::bop
