#include "calibration/calibration_file.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

#include "core/error.hpp"

namespace flowput::calibration {

namespace {

std::string list(const double* v, int n) {
  std::ostringstream s;
  s.precision(12);
  s << '[';
  for (int i = 0; i < n; ++i) s << (i ? ", " : "") << v[i];
  s << ']';
  return s.str();
}

std::string pose_list(const Pose& T) {
  double m[16];
  for (int k = 0; k < 16; ++k) m[k] = T.matrix()(k / 4, k % 4);
  return list(m, 16);
}

void write_camera(std::ostream& o, const CameraModel& c, const char* pose_key, const Pose& T) {
  const double d[5] = {c.distortion.k1, c.distortion.k2, c.distortion.p1, c.distortion.p2, c.distortion.k3};
  o << "  width: " << c.width << "\n  height: " << c.height << "\n  fx: " << c.fx << "\n  fy: " << c.fy
    << "\n  cx: " << c.cx << "\n  cy: " << c.cy << "\n  distortion: " << list(d, 5) << "  # k1 k2 p1 p2 k3\n  "
    << pose_key << ": " << pose_list(T) << "  # 4x4 row-major, metres\n";
}

// A YAML map read key by key: every key must be known, every read says where it failed.
class Reader {
 public:
  Reader(YAML::Node node, std::string where, std::string path) : node_(std::move(node)), where_(std::move(where)), path_(std::move(path)) {
    if (!node_.IsMap()) fail(node_, (path_.empty() ? std::string("the file") : "'" + path_ + "'") + " must be a map");
  }
  [[noreturn]] void fail(const YAML::Node& at, const std::string& what) const {
    const int line = at.IsDefined() && at.Mark().line >= 0 ? at.Mark().line + 1 : node_.Mark().line + 1;
    throw InputError(where_ + ":" + std::to_string(line), what);
  }
  std::string key(const std::string& k) const { return path_.empty() ? k : path_ + "." + k; }
  YAML::Node need(const std::string& k) {
    known_.insert(k);
    const YAML::Node n = node_[k];
    if (!n.IsDefined() || n.IsNull()) fail(node_, "missing key '" + key(k) + "'");
    return n;
  }
  YAML::Node maybe(const std::string& k) {
    known_.insert(k);
    return node_[k];
  }
  template <typename T>
  T get(const std::string& k) {
    const YAML::Node n = need(k);
    try {
      return n.as<T>();
    } catch (const YAML::Exception&) {
      fail(n, "'" + key(k) + "': expected a " + (std::is_same_v<T, int> ? "whole number" : std::is_same_v<T, std::string> ? "string" : "number"));
    }
  }
  double number(const std::string& k) {
    const double v = get<double>(k);
    if (!std::isfinite(v)) fail(node_[k], "'" + key(k) + "' must be finite");
    return v;
  }
  std::vector<double> numbers(const std::string& k, size_t n) {
    const YAML::Node l = need(k);
    if (!l.IsSequence() || l.size() != n) fail(l, "'" + key(k) + "': expected a list of " + std::to_string(n) + " numbers");
    std::vector<double> v;
    for (size_t i = 0; i < n; ++i) {
      try {
        v.push_back(l[i].as<double>());
      } catch (const YAML::Exception&) {
        fail(l[i], "'" + key(k) + "[" + std::to_string(i) + "]': expected a number");
      }
      if (!std::isfinite(v.back())) fail(l[i], "'" + key(k) + "[" + std::to_string(i) + "]' must be finite");
    }
    return v;
  }
  Reader child(const std::string& k) { return Reader(need(k), where_, key(k)); }
  void no_unknown_keys() const {
    for (auto it = node_.begin(); it != node_.end(); ++it) {
      const std::string k = it->first.as<std::string>();
      if (!known_.count(k)) {
        std::string names;
        for (const auto& n : known_) names += (names.empty() ? "" : ", ") + n;
        fail(it->first, "unknown key '" + key(k) + "' (known here: " + names + ")");
      }
    }
  }
  const std::string& where() const { return where_; }
  int line() const { return node_.Mark().line + 1; }

 private:
  YAML::Node node_;
  std::string where_, path_;
  std::set<std::string> known_;
};

Pose read_pose(Reader& r, const std::string& k) {
  const std::vector<double> m = r.numbers(k, 16);
  Eigen::Matrix4d M;
  for (int i = 0; i < 16; ++i) M(i / 4, i % 4) = m[static_cast<size_t>(i)];
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-4 || R.determinant() < 0 ||
      (M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
    r.fail(r.need(k), "'" + r.key(k) + "' is not a rigid transform (rotation not orthonormal or last row not 0 0 0 1)");
  Pose T;
  T.matrix() = M.cast<float>();
  return T;
}

CameraModel read_camera(Reader& r) {
  CameraModel c;
  c.width = r.get<int>("width");
  c.height = r.get<int>("height");
  c.fx = r.number("fx");
  c.fy = r.number("fy");
  c.cx = r.number("cx");
  c.cy = r.number("cy");
  const std::vector<double> d = r.numbers("distortion", 5);
  c.distortion = {d[0], d[1], d[2], d[3], d[4]};
  try {
    c.validate(r.key("").substr(0, r.key("").size() - 1));
  } catch (const std::invalid_argument& e) {
    throw InputError(r.where() + ":" + std::to_string(r.line()), e.what());
  }
  return c;
}

}  // namespace

void save_calibration(const std::filesystem::path& file, const Calibration& c) {
  std::ostringstream o;
  o.precision(12);
  o << "# FlowPut camera-projector calibration (docs/CALIBRATION.md). Metres; poses 4x4 row-major, T_to_from.\n";
  o << "flowput_calibration: " << Calibration::kFormatVersion << "\n";
  o << "camera:  # the depth camera; colour is registered to it\n";
  write_camera(o, c.camera, "T_table_camera", c.T_table_camera);
  o << "table_plane:  # n . p + d = 0, camera frame, n towards the camera\n";
  const double n[3] = {c.table_plane_camera.normal.x(), c.table_plane_camera.normal.y(), c.table_plane_camera.normal.z()};
  o << "  normal_camera: " << list(n, 3) << "\n  d_m: " << c.table_plane_camera.d << "\n";
  o << "projector:\n";
  write_camera(o, c.projector, "T_table_projector", c.T_table_projector);
  o << "quality:\n  reprojection_median_px: " << c.quality.reprojection_median_px
    << "\n  reprojection_p95_px: " << c.quality.reprojection_p95_px << "\n  coverage: " << c.quality.coverage
    << "\n  correspondences: " << c.quality.correspondences << "\n  views: " << c.quality.views << "\n  source: \""
    << c.quality.source << "\"\n";
  std::ofstream f(file);
  if (!f) throw InputError(file.string(), "cannot write the calibration file");
  f << o.str();
  if (!f) throw InputError(file.string(), "writing the calibration file failed");
}

Calibration parse_calibration(const std::string& text, const std::string& where) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw InputError(where + ":" + std::to_string(e.mark.line + 1), "YAML syntax error: " + e.msg);
  }
  if (!root.IsDefined() || root.IsNull()) throw InputError(where, "the calibration file is empty");
  Reader r(root, where, "");
  Calibration c;
  const int version = r.get<int>("flowput_calibration");
  if (version != Calibration::kFormatVersion)
    r.fail(r.need("flowput_calibration"), "'flowput_calibration': format version " + std::to_string(version) +
                                              " is not supported (this build reads " + std::to_string(Calibration::kFormatVersion) + ")");
  {
    Reader cam = r.child("camera");
    c.camera = read_camera(cam);
    c.T_table_camera = read_pose(cam, "T_table_camera");
    cam.no_unknown_keys();
  }
  {
    Reader pl = r.child("table_plane");
    const std::vector<double> n = pl.numbers("normal_camera", 3);
    const Eigen::Vector3d nv(n[0], n[1], n[2]);
    if (std::abs(nv.norm() - 1) > 1e-3) pl.fail(pl.need("normal_camera"), "'table_plane.normal_camera' must be a unit vector");
    c.table_plane_camera.normal = nv.normalized().cast<float>();
    c.table_plane_camera.d = static_cast<float>(pl.number("d_m"));
    pl.no_unknown_keys();
  }
  {
    Reader pr = r.child("projector");
    c.projector = read_camera(pr);
    c.T_table_projector = read_pose(pr, "T_table_projector");
    pr.no_unknown_keys();
  }
  if (r.maybe("quality").IsDefined()) {
    Reader q = r.child("quality");
    c.quality.reprojection_median_px = q.number("reprojection_median_px");
    c.quality.reprojection_p95_px = q.number("reprojection_p95_px");
    c.quality.coverage = q.number("coverage");
    c.quality.correspondences = q.get<int>("correspondences");
    c.quality.views = q.get<int>("views");
    if (q.maybe("source").IsDefined()) c.quality.source = q.get<std::string>("source");
    q.no_unknown_keys();
  }
  r.no_unknown_keys();
  return c;
}

Calibration load_calibration(const std::filesystem::path& file) {
  std::ifstream f(file);
  if (!f) throw InputError(file.string(), "cannot open the calibration file");
  std::stringstream s;
  s << f.rdbuf();
  return parse_calibration(s.str(), file.string());
}

}  // namespace flowput::calibration
