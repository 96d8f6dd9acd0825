#include "cli/cmd_layout_elements.hpp"

#include <nlohmann/json.hpp>

#include <numbers>
#include <optional>

#include "core/angles.hpp"
#include "core/error.hpp"

namespace flowput::cli {
namespace {


float num(const nlohmann::json& j, const std::string& where) {
  if (!j.is_number()) throw InputError(where, "expected a number");
  return j.get<float>();
}

Eigen::Vector2f pair(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 2) throw InputError(where, "expected two numbers [a, b]");
  return {num(j[0], where), num(j[1], where)};
}

}  // namespace

ElementsFile parse_elements(const std::string& text, const std::string& file, const BopFrame& f, const BopSceneInfo& info,
                            const Pose& T_table_camera) {
  nlohmann::json root;
  try {
    root = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    throw InputError(file, std::string("not JSON: ") + e.what());
  }
  if (!root.is_object() || !root.contains("elements") || !root["elements"].is_array())
    throw InputError(file, "expected an object with an \"elements\" list");
  for (const auto& [k, v] : root.items())
    if (k != "elements" && k != "config") throw InputError(file, "unknown key '" + k + "'");
  ElementsFile p;
  if (root.contains("config")) {
    const auto& c = root["config"];
    const std::string w = file + ": config";
    if (!c.is_object()) throw InputError(w, "expected an object");
    for (const auto& [k, v] : c.items()) {
      if (k == "algorithm") {
        const auto a = layout::algorithm_from_string(v.is_string() ? v.get<std::string>() : "");
        if (!a) throw InputError(w + ".algorithm", "one of praxis, praxis_reparam, bobyqa, cobyla, neldermead, sbplx");
        p.config.algorithm = *a;
      } else if (k == "time_budget_ms") p.config.time_budget_ms = num(v, w + "." + k);
      else if (k == "hysteresis") p.config.hysteresis = num(v, w + "." + k);
      else if (k == "orders") p.config.orders = static_cast<int>(num(v, w + "." + k));
      else if (k == "search_radius") p.config.search_radius = num(v, w + "." + k);
      else throw InputError(w, "unknown key '" + k + "'");
    }
  }
  for (size_t i = 0; i < root["elements"].size(); ++i) {
    const auto& j = root["elements"][i];
    const std::string w = file + ": elements[" + std::to_string(i) + "]";
    if (!j.is_object()) throw InputError(w, "expected an object");
    layout::Element e;
    std::optional<Eigen::Vector2f> anchor;
    Eigen::Vector2f offset = Eigen::Vector2f::Zero();
    std::string anchor_object;
    for (const auto& [k, v] : j.items()) {
      const std::string wk = w + "." + k;
      if (k == "id") {
        if (!v.is_string()) throw InputError(wk, "expected a string");
        e.id = v.get<std::string>();
      } else if (k == "size") {
        const Eigen::Vector2f s = pair(v, wk);
        e.width = s.x();
        e.height = s.y();
      } else if (k == "anchor") anchor = pair(v, wk);
      else if (k == "anchor_object") {
        if (!v.is_string() && !v.is_number_integer()) throw InputError(wk, "expected an object's name or id");
        anchor_object = v.is_string() ? v.get<std::string>() : std::to_string(v.get<int>());
      }
      else if (k == "anchor_offset") offset = pair(v, wk);
      else if (k == "preferred_scale") e.preferred_scale = num(v, wk);
      else if (k == "scale") {
        const Eigen::Vector2f s = pair(v, wk);
        e.s_min = s.x();
        e.s_max = s.y();
      } else if (k == "angle_deg") {
        const Eigen::Vector2f a = pair(v, wk);
        e.alpha_min = static_cast<float>(a.x() * kDegD);
        e.alpha_max = static_cast<float>(a.y() * kDegD);
      } else if (k == "facing_deg") e.facing = static_cast<float>(num(v, wk) * kDegD);
      else if (k == "weights") {
        if (!v.is_object()) throw InputError(wk, "expected {\"P\", \"pos\", \"angle\", \"scale\"}");
        for (const auto& [wk2, wv] : v.items()) {
          if (wk2 == "P") e.w_P = num(wv, wk + ".P");
          else if (wk2 == "pos") e.w_pos = num(wv, wk + ".pos");
          else if (wk2 == "angle") e.w_angle = num(wv, wk + ".angle");
          else if (wk2 == "scale") e.w_scale = num(wv, wk + ".scale");
          else throw InputError(wk, "unknown weight '" + wk2 + "'");
        }
      } else if (k == "priority") e.priority = static_cast<int>(num(v, wk));
      else if (k == "pinned") {
        if (!v.is_boolean()) throw InputError(wk, "expected true or false");
        e.pinned = v.get<bool>();
      } else throw InputError(w, "unknown key '" + k + "'");
    }
    if (e.id.empty()) throw InputError(w, "needs an \"id\"");
    if (!anchor_object.empty()) {
      bool found = false;
      for (const auto& gt : f.gt) {
        const BopObjectModel* m = info.find_object(gt.obj_id);
        if (std::to_string(gt.obj_id) == anchor_object || (m && m->name == anchor_object)) {
          const Pose T_table_object = T_table_camera * gt.T_camera_object;
          anchor = T_table_object.translation().head<2>();
          found = true;
          break;
        }
      }
      if (!found) throw InputError(w + ".anchor_object", "no object '" + anchor_object + "' in this frame's ground truth");
    }
    if (!anchor) throw InputError(w, "needs \"anchor\": [x, y] or \"anchor_object\"");
    e.anchor = *anchor + offset;
    p.elements.push_back(e);
  }
  return p;
}

}  // namespace flowput::cli
