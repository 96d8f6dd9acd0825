#include "sim/scenario.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "core/angles.hpp"
#include "core/error.hpp"
#include "sim/shapes.hpp"

namespace flowput::sim {
namespace {

// Reads one YAML mapping: every key must be asked for exactly by name, and finish() reports any
// key nobody asked for, with its line, so that typos are errors rather than silently ignored.
class MapReader {
 public:
  MapReader(const YAML::Node& node, std::string where, std::string path)
      : node_(node), where_(std::move(where)), path_(std::move(path)) {
    if (!node_.IsMap()) fail(node_, "expected a mapping of keys");
  }

  [[noreturn]] void fail(const YAML::Node& at, const std::string& what) const {
    const int line = at.Mark().line >= 0 ? at.Mark().line + 1 : node_.Mark().line + 1;
    throw InputError(where_ + ":" + std::to_string(line), (path_.empty() ? "" : path_ + ": ") + what);
  }

  bool has(const std::string& key) {
    seen_.insert(key);
    return static_cast<bool>(node_[key]);
  }
  YAML::Node child(const std::string& key) {
    seen_.insert(key);
    return node_[key];
  }
  std::string key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  template <typename T>
  void get(const std::string& key, T& out) {
    seen_.insert(key);
    const YAML::Node n = node_[key];
    if (!n) return;
    try {
      out = n.as<T>();
    } catch (const YAML::Exception&) {
      throw InputError(where_ + ":" + std::to_string(n.Mark().line + 1), key_path(key) + ": expected " + type_name<T>());
    }
  }

  template <int N>
  void get_vec(const std::string& key, Eigen::Matrix<float, N, 1>& out) {
    seen_.insert(key);
    const YAML::Node n = node_[key];
    if (!n) return;
    out = parse_vec<N>(n, key_path(key));
  }

  template <int N>
  Eigen::Matrix<float, N, 1> parse_vec(const YAML::Node& n, const std::string& what) const {
    if (!n.IsSequence() || static_cast<int>(n.size()) != N)
      throw InputError(where_ + ":" + std::to_string(n.Mark().line + 1), what + ": expected a list of " + std::to_string(N) + " numbers");
    Eigen::Matrix<float, N, 1> v;
    for (int i = 0; i < N; ++i) {
      try {
        v[i] = n[i].as<float>();
      } catch (const YAML::Exception&) {
        throw InputError(where_ + ":" + std::to_string(n.Mark().line + 1), what + ": expected numbers");
      }
      if (!std::isfinite(v[i])) throw InputError(where_ + ":" + std::to_string(n.Mark().line + 1), what + ": numbers must be finite");
    }
    return v;
  }

  void finish() const {
    for (auto it = node_.begin(); it != node_.end(); ++it) {
      if (!it->first.IsScalar())
        throw InputError(where_ + ":" + std::to_string(it->first.Mark().line + 1),
                         (path_.empty() ? std::string("a key") : "a key in '" + path_ + "'") + " is not a plain name");
      const std::string k = it->first.as<std::string>();
      if (!seen_.count(k)) {
        std::string known;
        for (const auto& s : seen_) known += (known.empty() ? "" : ", ") + s;
        throw InputError(where_ + ":" + std::to_string(it->first.Mark().line + 1),
                         "unknown key '" + key_path(k) + "' (known here: " + known + ")");
      }
    }
  }

  const std::string& where() const { return where_; }
  int line() const { return node_.Mark().line + 1; }

 private:
  template <typename T>
  static std::string type_name() {
    if constexpr (std::is_same_v<T, std::string>) return "a string";
    else if constexpr (std::is_same_v<T, bool>) return "true or false";
    else if constexpr (std::is_integral_v<T>) return "an integer";
    else return "a number";
  }

  YAML::Node node_;
  std::string where_, path_;
  std::set<std::string> seen_;
};

void require(bool ok, const MapReader& r, const std::string& what) {
  if (!ok) throw InputError(r.where() + ":" + std::to_string(r.line()), what);
}

Rgb8 parse_color(MapReader& r, const std::string& key, Rgb8 def) {
  Eigen::Vector3f c(def.r, def.g, def.b);
  r.get_vec<3>(key, c);
  for (int i = 0; i < 3; ++i) require(c[i] >= 0 && c[i] <= 255, r, r.key_path(key) + ": colour components are 0..255");
  return {static_cast<std::uint8_t>(c[0]), static_cast<std::uint8_t>(c[1]), static_cast<std::uint8_t>(c[2])};
}

void parse_desk_errors(MapReader& r, DeskErrorConfig& d) {
  r.get("enabled", d.enabled);
  r.get("bias_radial_m", d.bias_radial_m);
  r.get("bias_lowfreq_m", d.bias_lowfreq_m);
  r.get("bias_cell_frac", d.bias_cell_frac);
  require(d.bias_cell_frac > 0.01f && d.bias_cell_frac <= 2, r, r.key_path("bias_cell_frac") + ": 0.01 to 2 image widths");
  r.get("unit", d.unit);
  r.get("warp_sag_m", d.warp_sag_m);
  r.get("warp_lowfreq_m", d.warp_lowfreq_m);
  r.get("warp_cell_m", d.warp_cell_m);
  require(d.warp_cell_m >= 0.01f, r, r.key_path("warp_cell_m") + ": metres, >= 0.01");
  r.get("warp_board_width_m", d.warp_board_width_m);
  require(d.warp_board_width_m == 0 || d.warp_board_width_m >= 0.02f, r, r.key_path("warp_board_width_m") + ": metres, 0 (one board) or >= 0.02");
  r.get("warp_board_step_m", d.warp_board_step_m);
  r.get("drift_elapsed_s", d.drift_elapsed_s);
  require(d.drift_elapsed_s >= 0, r, r.key_path("drift_elapsed_s") + ": seconds, >= 0");
  r.get("drift_warmup_m", d.drift_warmup_m);
  r.get("drift_warmup_tau_s", d.drift_warmup_tau_s);
  require(d.drift_warmup_tau_s > 0, r, r.key_path("drift_warmup_tau_s") + ": seconds, > 0");
  r.get("drift_tilt_deg_per_hour", d.drift_tilt_deg_per_hour);
  r.get("drift_tilt_axis_deg", d.drift_tilt_axis_deg);
  r.get("multipath_m", d.multipath_m);
  r.get("multipath_decay_m", d.multipath_decay_m);
  require(d.multipath_decay_m > 0, r, r.key_path("multipath_decay_m") + ": metres, > 0");
  r.get("multipath_wall_height_m", d.multipath_wall_height_m);
  r.get("material_offset_m", d.material_offset_m);
  r.get("material_bright", d.material_bright);
  r.get("material_dark", d.material_dark);
  require(d.material_dark < d.material_bright, r, r.key_path("material_dark") + ": must be below material_bright");
  r.finish();
}

void parse_noise(MapReader& r, DepthNoiseConfig& n) {
  // A preset first (the whole config), then the keys given beside it over it.
  if (r.has("preset")) {
    std::string preset;
    r.get("preset", preset);
    try {
      n = depth_noise_preset(preset);
    } catch (const std::invalid_argument& e) {
      require(false, r, r.key_path("preset") + ": " + e.what());
    }
  }
  if (r.has("desk")) {
    MapReader d(r.child("desk"), r.where(), r.key_path("desk"));
    parse_desk_errors(d, n.desk);
  }
  r.get("enabled", n.enabled);
  r.get("sigma_base_m", n.sigma_base_m);
  r.get("sigma_per_m", n.sigma_per_m);
  r.get("sigma_quadratic_per_m", n.sigma_quadratic_per_m);
  r.get("sigma_quadratic_ref_m", n.sigma_quadratic_ref_m);
  r.get("incidence_exponent", n.incidence_exponent);
  r.get("max_incidence_gain", n.max_incidence_gain);
  r.get("radial_gain", n.radial_gain);
  r.get("wobble_fraction", n.wobble_fraction);
  r.get("wobble_cell_px", n.wobble_cell_px);
  r.get("flying_edge_threshold_m", n.flying_edge_threshold_m);
  r.get("flying_probability", n.flying_probability);
  r.get("flying_eight_neighbours", n.flying_eight_neighbours);
  r.get("grazing_cos_start", n.grazing_cos_start);
  r.get("grazing_cos_full", n.grazing_cos_full);
  r.get("random_dropout_rate", n.random_dropout_rate);
  r.get("disparity_step_px", n.disparity_step_px);
  r.get("focal_baseline_px_m", n.focal_baseline_px_m);
  r.get("depth_step_m", n.depth_step_m);
  r.get("min_range_m", n.min_range_m);
  r.get("max_range_m", n.max_range_m);
  r.finish();
}

PathSpec parse_path(MapReader& r);

void parse_table(MapReader& r, TableSpec& t) {
  Eigen::Vector2f size(t.texture.size_x, t.texture.size_y);
  r.get_vec<2>("size", size);
  require(size.x() > 0.1f && size.y() > 0.1f && size.x() < 10 && size.y() < 10, r, r.key_path("size") + ": 0.1 to 10 m");
  t.texture.size_x = size.x();
  t.texture.size_y = size.y();
  r.get("height", t.height);
  r.get("metres_per_pixel", t.texture.metres_per_pixel);
  require(t.texture.metres_per_pixel >= 0.0002f && t.texture.metres_per_pixel <= 0.01f, r,
          r.key_path("metres_per_pixel") + ": 0.0002 to 0.01 m");
  r.get("base", t.texture.base);
  require(t.texture.base == "wood" || t.texture.base == "white", r, r.key_path("base") + ": 'wood' or 'white'");
  r.get("seed", t.texture.seed);
  if (r.has("items")) {
    const YAML::Node items = r.child("items");
    require(items.IsSequence(), r, r.key_path("items") + ": expected a list");
    for (size_t i = 0; i < items.size(); ++i) {
      MapReader ir(items[i], r.where(), r.key_path("items[" + std::to_string(i) + "]"));
      TableTextureSpec::Item item;
      ir.get("kind", item.kind);
      require(item.kind == "document" || item.kind == "notebook", ir, ir.key_path("kind") + ": 'document' or 'notebook'");
      ir.get_vec<2>("centre", item.centre);
      float angle_deg = 0;
      ir.get("angle_deg", angle_deg);
      item.angle = angle_deg * kDeg;
      item.size = item.kind == "document" ? Eigen::Vector2f(0.21f, 0.297f) : Eigen::Vector2f(0.15f, 0.21f);
      ir.get_vec<2>("size", item.size);
      if (ir.has("path")) {
        // A moving item: waypoints, speed and start as an object's path (no preset, no yaw).
        MapReader pr(ir.child("path"), ir.where(), ir.key_path("path"));
        const PathSpec ps = parse_path(pr);
        require(ps.preset.empty() && ps.yaw_offset_deg == 0 && ps.heights.empty(), ir,
                ir.key_path("path") + ": an item's path takes [x, y] waypoints, speed and start only");
        item.path = ps.waypoints;
        item.path_speed = ps.speed;
        item.path_start = ps.start;
      }
      ir.finish();
      t.texture.items.push_back(item);
    }
  }
  r.finish();
}

PathSpec parse_path(MapReader& r) {
  PathSpec p;
  r.get("preset", p.preset);
  if (r.has("waypoints")) {
    const YAML::Node w = r.child("waypoints");
    require(w.IsSequence(), r, r.key_path("waypoints") + ": expected a list of [x, y]");
    bool lifted = false;
    for (size_t i = 0; i < w.size(); ++i) {
      const std::string what = r.key_path("waypoints[" + std::to_string(i) + "]");
      const size_t n = w[i].IsSequence() ? w[i].size() : 0;
      if (n == 3 || n == 4) {
        // [x, y, height] or [x, y, height, tilt_deg]: a path that leaves the table.
        Eigen::Vector4f v = Eigen::Vector4f::Zero();
        if (n == 3)
          v.head<3>() = r.parse_vec<3>(w[i], what);
        else
          v = r.parse_vec<4>(w[i], what);
        p.waypoints.emplace_back(v.x(), v.y());
        p.heights.push_back(v.z());
        p.tilts_deg.push_back(n == 4 ? v.w() : 0.0f);
        require(v.z() >= 0 && v.z() < 1, r, what + ": height 0 to 1 m above the table");
        require(std::abs(p.tilts_deg.back()) <= 90, r, what + ": tilt -90 to 90 degrees");
        lifted = true;
      } else {
        p.waypoints.push_back(r.parse_vec<2>(w[i], what));
        p.heights.push_back(0);
        p.tilts_deg.push_back(0);
      }
    }
    if (!lifted) p.heights.clear(), p.tilts_deg.clear();
  }
  require(p.preset.empty() || p.preset == "paper_215cm", r, r.key_path("preset") + ": the only preset is 'paper_215cm'");
  require(!p.preset.empty() || p.waypoints.size() >= 2, r, r.where() + ": a path needs a preset or at least 2 waypoints");
  r.get("speed", p.speed);
  require(p.speed > 0 && p.speed < 5, r, r.key_path("speed") + ": metres per second, 0 to 5");
  r.get("start", p.start);
  r.get("yaw_offset_deg", p.yaw_offset_deg);
  r.finish();
  return p;
}

TouchSpec parse_touch(MapReader& r) {
  TouchSpec t;
  r.get("target", t.target);
  int forms = 0;
  if (r.has("top")) {
    Eigen::Vector2f xy;
    r.get_vec<2>("top", xy);
    t.ray_from = Eigen::Vector3f(xy.x(), xy.y(), 1.0f);
    t.ray_dir = -Eigen::Vector3f::UnitZ();
    ++forms;
  }
  if (r.has("side")) {
    MapReader s(r.child("side"), r.where(), r.key_path("side"));
    Eigen::Vector3f at = Eigen::Vector3f::Zero();
    Eigen::Vector2f dir(1, 0);
    s.get_vec<3>("at", at);
    s.get_vec<2>("dir", dir);
    s.finish();
    require(dir.norm() > 0, r, r.key_path("side.dir") + ": must not be zero");
    t.ray_dir = Eigen::Vector3f(dir.x(), dir.y(), 0).normalized();
    t.ray_from = at - t.ray_dir * 1.0f;  // start a metre outside and cast inwards
    ++forms;
  }
  if (r.has("ray")) {
    MapReader s(r.child("ray"), r.where(), r.key_path("ray"));
    s.get_vec<3>("from", t.ray_from);
    s.get_vec<3>("dir", t.ray_dir);
    s.finish();
    require(t.ray_dir.norm() > 0, r, r.key_path("ray.dir") + ": must not be zero");
    ++forms;
  }
  require(forms == 1, r, r.where() + ": a touch needs exactly one of 'top', 'side' or 'ray'");
  r.get("start", t.start);
  r.get("dwell", t.dwell);
  require(t.dwell >= 0, r, r.key_path("dwell") + ": seconds, >= 0");
  r.get("gap", t.gap);
  require(t.gap >= 0 && t.gap < 0.2f, r, r.key_path("gap") + ": metres, 0 (touch) to 0.2 (hover)");
  if (r.has("approach")) {
    Eigen::Vector3f a;
    r.get_vec<3>("approach", a);
    require(a.norm() > 0, r, r.key_path("approach") + ": must not be zero");
    t.approach = a.normalized();
  }
  r.finish();
  return t;
}

void parse_camera(MapReader& r, CameraSpec& c) {
  r.get("model", c.model);
  require(c.model == "kinect_v2" || c.model.rfind("calib:", 0) == 0, r,
          r.key_path("model") + ": 'kinect_v2' or 'calib:PATH/calib_ir.yaml' (an iai_kinect2 calibration)");
  r.get_vec<3>("position", c.position);
  r.get_vec<3>("look_at", c.look_at);
  require((c.position - c.look_at).norm() > 0.1f, r, r.key_path("position") + ": camera must be > 0.1 m from look_at");
  if (r.has("noise")) {
    MapReader n(r.child("noise"), r.where(), r.key_path("noise"));
    parse_noise(n, c.noise);
  }
  r.finish();
}

void parse_projector(MapReader& r, ProjectorSpec& p) {
  r.get("enabled", p.enabled);
  r.get("width", p.width);
  r.get("height", p.height);
  require(p.width >= 16 && p.height >= 16 && p.width <= 8192 && p.height <= 8192, r, r.key_path("width") + ": 16 to 8192 pixels");
  r.get("fov_x_deg", p.fov_x_deg);
  require(p.fov_x_deg > 1 && p.fov_x_deg < 150, r, r.key_path("fov_x_deg") + ": 1 to 150 degrees");
  r.get_vec<3>("position", p.position);
  r.get_vec<3>("look_at", p.look_at);
  r.get("image", p.image);
  r.get("brightness", p.brightness);
  require(p.brightness >= 0 && p.brightness <= 10, r, r.key_path("brightness") + ": 0 to 10");
  r.get_vec<5>("distortion", p.distortion);
  require(p.distortion.cwiseAbs().maxCoeff() < 1, r, r.key_path("distortion") + ": k1 k2 p1 p2 k3, each between -1 and 1");
  r.finish();
}

// Applies "a.b[2].c=value" to root.
void apply_override(YAML::Node root, const std::string& assignment) {
  const auto eq = assignment.find('=');
  const std::string where = "--set " + assignment;
  if (eq == std::string::npos || eq == 0) throw InputError(where, "expected key.path=value");
  const std::string path = assignment.substr(0, eq);
  YAML::Node value;
  try {
    value = YAML::Load(assignment.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    throw InputError(where, "the value is not valid YAML: " + e.msg);
  }
  // Split into keys and [index] parts.
  std::vector<std::pair<std::string, int>> parts;  // (key, -1) or ("", index)
  size_t i = 0;
  while (i < path.size()) {
    if (path[i] == '.') {
      ++i;
    } else if (path[i] == '[') {
      const auto close = path.find(']', i);
      if (close == std::string::npos) throw InputError(where, "unclosed [");
      try {
        parts.emplace_back("", std::stoi(path.substr(i + 1, close - i - 1)));
      } catch (const std::exception&) {
        throw InputError(where, "a list index must be a number");
      }
      i = close + 1;
    } else {
      const auto end = path.find_first_of(".[", i);
      parts.emplace_back(path.substr(i, end - i), -1);
      i = end == std::string::npos ? path.size() : end;
    }
  }
  if (parts.empty()) throw InputError(where, "empty key path");
  std::vector<YAML::Node> chain{root};
  for (size_t k = 0; k < parts.size(); ++k) {
    YAML::Node cur = chain.back();
    const bool last = k + 1 == parts.size();
    if (parts[k].second >= 0) {
      const int idx = parts[k].second;
      if (!cur.IsSequence() || idx >= static_cast<int>(cur.size()))
        throw InputError(where, "there is no list element [" + std::to_string(idx) + "] there");
      if (last) cur[idx] = value;
      else chain.push_back(cur[idx]);
    } else {
      // A key the file does not have yet (undefined) becomes a mapping, as a null one does.
      if (cur.IsDefined() && !cur.IsMap() && !cur.IsNull()) throw InputError(where, "'" + parts[k].first + "' is not inside a mapping");
      if (last) cur[parts[k].first] = value;
      else chain.push_back(cur[parts[k].first]);
    }
  }
}

}  // namespace

Scenario parse_scenario(const std::string& text, const std::string& where, const std::filesystem::path& base_dir,
                        const std::vector<std::string>& overrides) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw InputError(where + ":" + std::to_string(e.mark.line + 1), "YAML syntax error: " + e.msg);
  }
  if (!root || root.IsNull()) throw InputError(where, "the scenario file is empty");
  for (const auto& o : overrides) apply_override(root, o);
  Scenario s;
  s.base_dir = base_dir;
  MapReader r(root, where, "");
  r.get("name", s.name);
  r.get("description", s.description);
  r.get("fps", s.fps);
  require(s.fps > 0 && s.fps <= 240, r, "fps: 0 to 240");
  r.get("frames", s.frames);
  require(s.frames >= 1 && s.frames <= 1000000, r, "frames: 1 to 1000000");
  r.get("seed", s.seed);
  if (r.has("table")) {
    MapReader t(r.child("table"), where, "table");
    parse_table(t, s.table);
  }
  if (r.has("camera")) {
    MapReader c(r.child("camera"), where, "camera");
    parse_camera(c, s.camera);
  }
  if (r.has("projector")) {
    MapReader p(r.child("projector"), where, "projector");
    parse_projector(p, s.projector);
  }
  auto list = [&](const std::string& key, auto&& each) {
    if (!r.has(key)) return;
    const YAML::Node n = r.child(key);
    if (!n.IsSequence()) throw InputError(where + ":" + std::to_string(n.Mark().line + 1), key + ": expected a list");
    for (size_t i = 0; i < n.size(); ++i) {
      MapReader item(n[i], where, key + "[" + std::to_string(i) + "]");
      each(item);
      item.finish();
    }
  };
  list("objects", [&](MapReader& o) {
    ObjectSpec spec;
    o.get("name", spec.name);
    o.get("model", spec.model);
    require(!spec.model.empty(), o, o.key_path("model") + ": required (a shape name or a mesh file)");
    if (spec.name.empty()) spec.name = spec.model + "_" + std::to_string(s.objects.size() + 1);
    for (const auto& other : s.objects)
      require(other.name != spec.name, o, o.key_path("name") + ": '" + spec.name + "' is used twice");
    o.get("unit", spec.unit);
    spec.color = parse_color(o, "color", spec.color);
    o.get_vec<3>("pose", spec.pose);
    o.get("symmetric", spec.symmetric);
    o.get("regions", spec.regions);
    if (o.has("path")) {
      MapReader p(o.child("path"), where, o.key_path("path"));
      spec.path = parse_path(p);
    }
    if (o.has("rests")) {
      const YAML::Node rests = o.child("rests");
      require(rests.IsSequence() && rests.size() > 0, o, o.key_path("rests") + ": expected a non-empty list");
      require(!spec.path, o, o.key_path("rests") + ": an object has either a path or rests");
      for (size_t i = 0; i < rests.size(); ++i) {
        MapReader rr(rests[i], where, o.key_path("rests[" + std::to_string(i) + "]"));
        RestSpec rest;
        rr.get_vec<3>("pose", rest.pose);
        rr.get_vec<2>("tilt_deg", rest.tilt_deg);
        rr.get("duration", rest.duration);
        require(rest.duration > 0, rr, rr.key_path("duration") + ": seconds, > 0");
        rr.finish();
        spec.rests.push_back(rest);
      }
    }
    s.objects.push_back(spec);
  });
  list("clutter", [&](MapReader& o) {
    ClutterSpec spec;
    o.get("model", spec.model);
    require(!spec.model.empty(), o, o.key_path("model") + ": required");
    o.get("unit", spec.unit);
    spec.color = parse_color(o, "color", spec.color);
    o.get_vec<3>("pose", spec.pose);
    s.clutter.push_back(spec);
  });
  auto has_object = [&](const std::string& name) {
    for (const auto& o : s.objects)
      if (o.name == name) return true;
    return false;
  };
  list("hands", [&](MapReader& h) {
    HandSpec spec;
    h.get("name", spec.name);
    if (spec.name.empty()) spec.name = "hand_" + std::to_string(s.hands.size() + 1);
    h.get("side", spec.side);
    require(spec.side == "south" || spec.side == "north" || spec.side == "east" || spec.side == "west", h,
            h.key_path("side") + ": south, north, east or west");
    h.get("offset", spec.offset);
    h.get("shape", spec.shape);
    require(spec.shape == "finger" || spec.shape == "capsule", h, h.key_path("shape") + ": finger or capsule");
    h.get("finger_width", spec.finger_width);
    require(spec.finger_width == 0 || (spec.finger_width >= 0.008f && spec.finger_width <= 0.03f), h,
            h.key_path("finger_width") + ": 0 (drawn from the seed) or 0.008 to 0.03 metres");
    h.get("carry", spec.carry);
    require(spec.carry.empty() || has_object(spec.carry), h, h.key_path("carry") + ": no object named '" + spec.carry + "'");
    h.get("carry_start", spec.carry_start);
    h.get("carry_end", spec.carry_end);
    require(spec.carry_start < spec.carry_end, h, h.key_path("carry_end") + ": must come after carry_start (seconds)");
    if (h.has("touches")) {
      const YAML::Node ts = h.child("touches");
      require(ts.IsSequence(), h, h.key_path("touches") + ": expected a list");
      for (size_t i = 0; i < ts.size(); ++i) {
        MapReader t(ts[i], where, h.key_path("touches[" + std::to_string(i) + "]"));
        TouchSpec touch = parse_touch(t);
        require(touch.target == "table" || has_object(touch.target), t,
                t.key_path("target") + ": no object named '" + touch.target + "' (and not 'table')");
        spec.touches.push_back(touch);
      }
    }
    require(spec.carry.empty() || spec.touches.empty(), h, h.key_path("carry") + ": a carrying hand cannot also touch");
    s.hands.push_back(spec);
  });
  list("occluders", [&](MapReader& o) {
    OccluderSpec spec;
    o.get("object", spec.object);
    require(has_object(spec.object), o, o.key_path("object") + ": no object named '" + spec.object + "'");
    o.get("share", spec.share);
    require(spec.share >= 0 && spec.share <= 1, o, o.key_path("share") + ": 0 to 1");
    o.get("height_above", spec.height_above);
    require(spec.height_above > 0.002f, o, o.key_path("height_above") + ": metres, > 0.002");
    o.get("start", spec.start);
    require(std::isfinite(spec.start) && spec.start >= 0, o, o.key_path("start") + ": seconds, >= 0");
    s.occluders.push_back(spec);
  });
  r.finish();
  return s;
}

Scenario load_scenario(const std::filesystem::path& file, const std::vector<std::string>& overrides) {
  std::ifstream in(file);
  if (!in) throw InputError(file.string(), "cannot open the scenario file");
  std::stringstream ss;
  ss << in.rdbuf();
  Scenario s = parse_scenario(ss.str(), file.string(), file.parent_path(), overrides);
  if (s.name.empty()) s.name = file.stem().string();
  return s;
}

std::filesystem::path scenario_dir() {
  if (const char* env = std::getenv("FLOWPUT_SCENARIO_DIR")) return env;
  return std::filesystem::path(FLOWPUT_SOURCE_DIR) / "scenarios";
}

std::filesystem::path region_file(const Scenario& s, size_t k) {
  const ObjectSpec& o = s.objects.at(k);
  if (!o.regions.empty()) {
    const std::filesystem::path p(o.regions);
    return p.is_absolute() ? p : s.base_dir / p;
  }
  const std::vector<std::string> shapes = shape_names();
  if (std::find(shapes.begin(), shapes.end(), o.model) == shapes.end()) return {};
  const std::filesystem::path shipped = scenario_dir() / "regions" / (o.model + ".regions.json");
  std::error_code ec;
  return std::filesystem::exists(shipped, ec) ? shipped : std::filesystem::path();
}

std::vector<std::string> shipped_scenarios() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(scenario_dir(), ec))
    if (e.path().extension() == ".yaml") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

std::filesystem::path resolve_scenario(const std::string& name_or_path) {
  const std::filesystem::path p(name_or_path);
  if (std::filesystem::exists(p) && std::filesystem::is_regular_file(p)) return p;
  const std::filesystem::path shipped = scenario_dir() / (name_or_path + ".yaml");
  if (std::filesystem::exists(shipped)) return shipped;
  std::string known;
  for (const auto& n : shipped_scenarios()) known += (known.empty() ? "" : ", ") + n;
  throw InputError(name_or_path, "no such scenario file, and not a shipped scenario (shipped: " + known + ")");
}

}  // namespace flowput::sim
