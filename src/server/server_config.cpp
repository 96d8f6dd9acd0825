#include "server/server_config.hpp"

#include <yaml-cpp/yaml.h>

#include <set>
#include <vector>

#include "core/error.hpp"
#include "touch/touch_contacts.hpp"
#include "touch/touch_tracker.hpp"

namespace flowput::server {

namespace {

struct Reader {
  std::string where;
  void keys(const YAML::Node& n, const std::string& path, const std::set<std::string>& allowed) const {
    if (!n.IsMap()) throw InputError(where, (path.empty() ? "the file" : path) + " must be a mapping");
    for (const auto& kv : n) {
      if (!kv.first.IsScalar()) throw InputError(where + ":" + std::to_string(kv.first.Mark().line + 1), "a key must be a name, not a list or map");
      const std::string k = kv.first.as<std::string>();
      if (!allowed.count(k)) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        throw InputError(where + ":" + std::to_string(kv.first.Mark().line + 1), "unknown key '" + (path.empty() ? k : path + "." + k) + "' (known: " + list + ")");
      }
    }
  }
  template <typename T>
  void get(const YAML::Node& n, const char* key, T& out, double lo, double hi, const std::string& path) const {
    if (!n[key]) return;
    try {
      out = n[key].as<T>();
    } catch (const YAML::Exception&) {
      throw InputError(where + ":" + std::to_string(n[key].Mark().line + 1), path + key + ": not a number");
    }
    const double v = static_cast<double>(out);
    if (!(v >= lo && v <= hi))
      throw InputError(where + ":" + std::to_string(n[key].Mark().line + 1), path + key + " must be in " + std::to_string(lo) + ".." + std::to_string(hi));
  }
};

}  // namespace

ServerConfig load_server_config(const std::filesystem::path& file) {
  Reader r{file.string()};
  YAML::Node root;
  try {
    root = YAML::LoadFile(file.string());
  } catch (const YAML::BadFile&) {
    throw InputError(r.where, "cannot read the config file");
  } catch (const YAML::Exception& e) {
    throw InputError(r.where, std::string("malformed config: ") + e.what());
  }
  ServerConfig c;
  if (root.IsNull()) return c;
  r.keys(root, "", {"events", "move_threshold", "move_threshold_angle", "stall_after_s", "retry_failed_s", "background_nice", "sim_capture_nice", "models", "pipeline", "touch", "tuio", "viewers"});
  r.get(root, "move_threshold", c.move_threshold, 0, 1, "");
  r.get(root, "move_threshold_angle", c.move_threshold_angle, 0, 3.15, "");
  r.get(root, "stall_after_s", c.stall_after_s, 0.01, 3600, "");
  r.get(root, "retry_failed_s", c.retry_failed_s, 0.01, 3600, "");
  r.get(root, "background_nice", c.background.nice, 0, 19, "");
  r.get(root, "sim_capture_nice", c.sim_capture_nice, 0, 19, "");
  if (const YAML::Node e = root["events"]) {
    r.keys(e, "events", {"max_queue"});
    r.get(e, "max_queue", c.events.max_queue, 1, 1e7, "events.");
  }
  if (const YAML::Node m = root["models"]) {
    r.keys(m, "models", {"max_mesh_bytes", "max_triangles", "min_size", "max_size", "max_models", "max_name_length"});
    r.get(m, "max_mesh_bytes", c.models.max_mesh_bytes, 1, 1u << 30, "models.");
    r.get(m, "max_triangles", c.models.max_triangles, 1, 1e8, "models.");
    r.get(m, "min_size", c.models.min_size, 0.001, 10, "models.");
    r.get(m, "max_size", c.models.max_size, 0.001, 10, "models.");
    r.get(m, "max_models", c.models.max_models, 1, 10000, "models.");
    r.get(m, "max_name_length", c.models.max_name_length, 1, 1024, "models.");
  }
  if (const YAML::Node p = root["pipeline"]) {
    r.keys(p, "pipeline", {"claim_margin", "claim_share", "reacquire_radius", "forget_lost_after_s", "retry_rejected_after_s"});
    r.get(p, "claim_margin", c.pipeline.claim_margin, 0, 1, "pipeline.");
    r.get(p, "claim_share", c.pipeline.claim_share, 0, 1, "pipeline.");
    r.get(p, "reacquire_radius", c.pipeline.reacquire_radius, 0, 10, "pipeline.");
    r.get(p, "forget_lost_after_s", c.pipeline.forget_lost_after_s, 0, 1e6, "pipeline.");
    r.get(p, "retry_rejected_after_s", c.pipeline.retry_rejected_after_s, 0, 1e6, "pipeline.");
  }
  if (const YAML::Node t = root["touch"]) {
    // The touch module's contact search and tracker (touch/touch_contacts.hpp, touch_tracker.hpp).
    r.keys(t, "touch", {"fingertip_clearance", "down_sigmas", "up_sigmas", "frames_to_down", "frames_to_up", "match_distance", "min_cutoff_hz",
                        "beta", "area_distance", "fingertip_radius", "min_tip_area", "max_tip_area", "frames_to_up_unseen",
                        "lift_radius", "body_touch_distance"});
    touch::TouchTrackerConfig& k = c.touch.tracker;
    touch::ContactConfig& n = c.touch.contacts;
    r.get(t, "fingertip_clearance", k.fingertip_clearance, 0, 0.05, "touch.");
    r.get(t, "down_sigmas", k.down_sigmas, 0, 20, "touch.");
    r.get(t, "up_sigmas", k.up_sigmas, 0, 20, "touch.");
    r.get(t, "frames_to_down", k.frames_to_down, 1, 100, "touch.");
    r.get(t, "frames_to_up", k.frames_to_up, 1, 100, "touch.");
    r.get(t, "frames_to_up_unseen", k.frames_to_up_unseen, 1, 100, "touch.");
    r.get(t, "lift_radius", k.lift_radius, 0.001, 0.2, "touch.");
    r.get(t, "body_touch_distance", k.body_touch_distance, 0.001, 0.5, "touch.");
    r.get(t, "match_distance", k.match_distance, 0.001, 1, "touch.");
    r.get(t, "min_cutoff_hz", k.min_cutoff_hz, 0.001, 1000, "touch.");
    r.get(t, "beta", k.beta, 0, 10000, "touch.");
    r.get(t, "area_distance", n.area_distance, 0.001, 0.2, "touch.");
    r.get(t, "fingertip_radius", n.fingertip_radius, 0.001, 0.05, "touch.");
    r.get(t, "min_tip_area", n.min_tip_area, 0, 0.01, "touch.");
    r.get(t, "max_tip_area", n.max_tip_area, 0, 0.01, "touch.");
    if (k.up_sigmas < k.down_sigmas)
      throw InputError(r.where + ":" + std::to_string(t.Mark().line + 1), "touch.up_sigmas must be >= touch.down_sigmas (hysteresis)");
    if (n.max_tip_area < n.min_tip_area)
      throw InputError(r.where + ":" + std::to_string(t.Mark().line + 1), "touch.max_tip_area must be >= touch.min_tip_area");
    // The touch module's own checks (what the ranges above do not see: every length positive,
    // the thresholds' order), naming this file's touch section and the key.
    const std::string section = r.where + ":" + std::to_string(t.Mark().line + 1) + ": touch";
    touch::check_config(n, section);
    touch::check_config(k, section);
  }
  if (const YAML::Node t = root["tuio"]) {
    r.keys(t, "tuio", {"target", "area", "keepalive_s", "source"});
    TuioConfig tc;
    const std::string at = r.where + ":" + std::to_string(t.Mark().line + 1);
    try {
      if (t["target"]) tc.target = t["target"].as<std::string>();
      if (t["source"]) tc.source = t["source"].as<std::string>();
    } catch (const YAML::Exception&) {
      throw InputError(at, "tuio.target and tuio.source must be strings");
    }
    if (tc.target.empty()) throw InputError(at, "tuio.target must be HOST:PORT");
    r.get(t, "keepalive_s", tc.keepalive_s, 0.01, 3600, "tuio.");
    if (const YAML::Node a = t["area"]) {
      std::vector<float> v;
      try {
        v = a.as<std::vector<float>>();
      } catch (const YAML::Exception&) {
        v.clear();
      }
      if (v.size() != 4) throw InputError(r.where + ":" + std::to_string(a.Mark().line + 1), "tuio.area must be [x0, y0, x1, y1] (metres)");
      tc.x_min = v[0], tc.y_min = v[1], tc.x_max = v[2], tc.y_max = v[3];
    }
    check_tuio_area(tc, at + ": tuio.area");
    c.tuio = tc;
  }
  if (const YAML::Node vs = root["viewers"]) {
    // A list of seat names (south, east, north, west) or {name, eye: [x, y, z], hand: right|left}.
    const std::string at = r.where + ":" + std::to_string(vs.Mark().line + 1);
    if (!vs.IsSequence() || vs.size() == 0) throw InputError(at, "viewers must be a non-empty list of seats or {name, eye, hand}");
    for (const YAML::Node& v : vs) {
      const std::string vat = r.where + ":" + std::to_string(v.Mark().line + 1);
      layout::Viewer viewer;
      try {
        if (v.IsScalar()) {
          viewer = layout::seat(c.background.grid, v.as<std::string>());
        } else {
          r.keys(v, "viewers[]", {"name", "eye", "hand"});
          viewer.name = v["name"] ? v["name"].as<std::string>() : "";
          const std::vector<float> eye = v["eye"] ? v["eye"].as<std::vector<float>>() : std::vector<float>{};
          if (eye.size() != 3) throw InputError(vat, "viewers[].eye must be [x, y, z] (metres, table frame)");
          viewer.eye = Eigen::Vector3f(eye[0], eye[1], eye[2]);
          const std::string hand = v["hand"] ? v["hand"].as<std::string>() : "right";
          if (hand != "right" && hand != "left") throw InputError(vat, "viewers[].hand must be right or left, got '" + hand + "'");
          viewer.hand = hand == "left" ? layout::Hand::left : layout::Hand::right;
        }
        if (viewer.name.empty() || viewer.name == "none") throw InputError(vat, "viewers[].name must be given (and not 'none')");
        layout::check_viewer(c.background.grid, viewer);
      } catch (const YAML::Exception&) {
        throw InputError(vat, "viewers[]: a seat name or {name: string, eye: [x, y, z], hand: right|left}");
      } catch (const InputError& e) {
        if (e.where() == vat) throw;
        throw InputError(vat, e.what());
      }
      for (const layout::Viewer& before : c.viewers)
        if (before.name == viewer.name) throw InputError(vat, "viewer '" + viewer.name + "' is named twice");
      c.viewers.push_back(viewer);
    }
  }
  return c;
}

}  // namespace flowput::server
