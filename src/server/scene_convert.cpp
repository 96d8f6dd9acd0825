#include "server/scene_convert.hpp"

#include "core/error.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>

#include "server/proto_convert.hpp"
#include "server/request_error.hpp"

namespace flowput::server {

namespace v1 = ::flowput::v1;

ImageMessage from_proto(const v1::Image& m) {
  ImageMessage out;
  out.encoding = static_cast<ImageEncoding>(m.encoding());
  out.width = static_cast<int>(std::min<std::uint32_t>(m.width(), 1u << 30));
  out.height = static_cast<int>(std::min<std::uint32_t>(m.height(), 1u << 30));
  out.data = m.data();
  return out;
}

void to_proto(const ImageMessage& m, v1::Image& out) {
  out.set_encoding(static_cast<v1::Image::Encoding>(m.encoding));
  out.set_width(static_cast<std::uint32_t>(m.width));
  out.set_height(static_cast<std::uint32_t>(m.height));
  out.set_data(m.data);
}

ImageMessage png_message(const render::RgbaImage& image) {
  cv::Mat rgba(image.height, image.width, CV_8UC4, const_cast<render::Rgba8*>(image.data.data()));
  cv::Mat bgra;
  cv::cvtColor(rgba, bgra, cv::COLOR_RGBA2BGRA);
  std::vector<std::uint8_t> buf;
  cv::imencode(".png", bgra, buf);
  ImageMessage m;
  m.encoding = ImageEncoding::png;
  m.width = image.width;
  m.height = image.height;
  m.data.assign(buf.begin(), buf.end());
  return m;
}

ElementAnchor from_proto(const v1::Anchor& a, const std::string& where) {
  ElementAnchor out;
  switch (a.target_case()) {
    case v1::Anchor::kTablePoint: out.point = from_proto(a.table_point(), where + ".table_point"); break;
    case v1::Anchor::kObjectPoint:
      if (a.object_point().object_id() == 0) throw RequestError(RequestError::Code::invalid_argument, where + ".object_point: object_id 0 is not an object (use table_point)");
      out.object_id = static_cast<int>(std::min<std::uint32_t>(a.object_point().object_id(), 1u << 30));
      out.point = from_proto(a.object_point().point_object(), where + ".object_point.point_object");
      break;
    default: throw RequestError(RequestError::Code::invalid_argument, where + " is missing: a table_point or an object_point");
  }
  return out;
}

void to_proto(const ElementAnchor& a, v1::Anchor& out) {
  if (a.object_id > 0) {
    out.mutable_object_point()->set_object_id(static_cast<std::uint32_t>(a.object_id));
    to_proto(a.point, *out.mutable_object_point()->mutable_point_object());
  } else {
    to_proto(a.point, *out.mutable_table_point());
  }
}

ElementSpec from_proto(const v1::Element& e, const SceneLimits& limits, bool decode) {
  ElementSpec out;
  out.id = e.element_id();
  const std::string where = "element '" + e.element_id() + "'";
  if (decode) {
    if (!e.has_content()) throw RequestError(RequestError::Code::invalid_argument, where + ": content is missing");
    out.content = std::make_shared<const render::RgbaImage>(decode_rgba(from_proto(e.content()), limits, where + ".content"));
  }
  out.size = Eigen::Vector2f(static_cast<float>(e.size().x()), static_cast<float>(e.size().y()));
  if (e.has_anchor()) out.anchor = from_proto(e.anchor(), where + ".anchor");
  else if (decode) throw RequestError(RequestError::Code::invalid_argument, where + ": anchor is missing");
  if (e.has_constraints()) {
    const v1::LayoutConstraints& c = e.constraints();
    out.max_distance = c.max_distance();
    // All four 0 is an app that set none (proto3 reads unset as 0): keep ElementSpec's defaults
    // rather than an element that ignores its anchor. (Debian's Python protoc has no proto3
    // `optional`, so presence cannot be told apart.)
    const bool none_set = c.weight_distance() == 0 && c.weight_projectability() == 0 && c.weight_facing() == 0 &&
                          c.weight_stability() == 0;
    if (!none_set) {
      out.w_distance = c.weight_distance();
      out.w_projectability = c.weight_projectability();
      out.w_facing = c.weight_facing();
      out.w_stability = c.weight_stability();
    }
    out.draw_line = c.draw_line();
    out.min_scale = c.min_scale() == 0 ? 0.6 : c.min_scale();
  }
  out.facing = static_cast<float>(e.user_facing_angle());
  if (std::isfinite(e.user_facing_angle()) && std::abs(e.user_facing_angle()) > 100)
    throw RequestError(RequestError::Code::invalid_argument, where + ": user_facing_angle must be within ±100 rad");
  out.pinned = e.pinned();
  out.priority = e.priority();
  out.viewer = e.viewer();
  try {
    out.dock = layout::dock_side_from_string(e.dock());
  } catch (const InputError& x) {
    throw RequestError(RequestError::Code::invalid_argument, where + ": dock '" + e.dock() + "' is not a side: left, right, front, back or none");
  }
  return out;
}

void to_proto(const ElementSpec& e, v1::Element& out) {
  out.set_element_id(e.id);
  if (e.content) to_proto(png_message(*e.content), *out.mutable_content());
  out.mutable_size()->set_x(e.size.x());
  out.mutable_size()->set_y(e.size.y());
  to_proto(e.anchor, *out.mutable_anchor());
  v1::LayoutConstraints* c = out.mutable_constraints();
  c->set_max_distance(e.max_distance);
  c->set_weight_distance(e.w_distance);
  c->set_weight_projectability(e.w_projectability);
  c->set_weight_facing(e.w_facing);
  c->set_weight_stability(e.w_stability);
  c->set_draw_line(e.draw_line);
  c->set_min_scale(e.min_scale);
  out.set_user_facing_angle(e.facing);
  out.set_pinned(e.pinned);
  out.set_priority(e.priority);
  out.set_viewer(e.viewer);
  out.set_dock(e.dock == layout::DockSide::none ? "" : layout::to_string(e.dock));
}

layout::Viewer from_proto(const v1::Viewer& v) {
  layout::Viewer out;
  out.name = v.name();
  if (!v.has_eye_table())
    throw RequestError(RequestError::Code::invalid_argument, "viewer '" + v.name() + "': eye_table is missing");
  out.eye = Eigen::Vector3f(static_cast<float>(v.eye_table().x()), static_cast<float>(v.eye_table().y()), static_cast<float>(v.eye_table().z()));
  out.hand = v.left_handed() ? layout::Hand::left : layout::Hand::right;
  return out;
}

void to_proto(const layout::Viewer& v, v1::Viewer& out) {
  out.set_name(v.name);
  out.mutable_eye_table()->set_x(v.eye.x());
  out.mutable_eye_table()->set_y(v.eye.y());
  out.mutable_eye_table()->set_z(v.eye.z());
  out.set_left_handed(v.hand == layout::Hand::left);
}

void to_proto(const Placement& p, v1::Placement& out) {
  out.set_element_id(p.id);
  out.mutable_centre_table()->set_x(p.centre.x());
  out.mutable_centre_table()->set_y(p.centre.y());
  out.set_angle(p.angle);
  out.set_visible(p.visible);
  out.set_reason(p.reason);
  out.set_scale(p.scale);
  out.mutable_anchor_table()->set_x(p.anchor_table.x());
  out.mutable_anchor_table()->set_y(p.anchor_table.y());
  out.set_status(p.status);
  out.set_layout_update(p.layout_update);
}

Placement from_proto(const v1::Placement& p) {
  Placement out;
  out.id = p.element_id();
  out.centre = Eigen::Vector2f(static_cast<float>(p.centre_table().x()), static_cast<float>(p.centre_table().y()));
  out.angle = static_cast<float>(p.angle());
  out.visible = p.visible();
  out.reason = p.reason();
  out.scale = static_cast<float>(p.scale());
  out.anchor_table = Eigen::Vector2f(static_cast<float>(p.anchor_table().x()), static_cast<float>(p.anchor_table().y()));
  out.status = p.status();
  out.layout_update = p.layout_update();
  return out;
}

void to_proto(const BackgroundReport& r, v1::BackgroundStatus& out) {
  out.set_running(r.running);
  out.set_updates(r.updates);
  out.set_frame(r.frame);
  out.set_seconds_since_update(r.seconds_since_update);
  out.set_map_ms(r.map_ms);
  out.set_projectability_ms(r.projectability_ms);
  out.set_layout_ms(r.layout_ms);
  out.set_max_space_ms(r.max_space_ms);
  out.set_total_ms(r.total_ms);
  out.set_median_total_ms(r.median_total_ms);
  out.set_elements(static_cast<std::uint32_t>(r.elements));
  out.set_hidden(static_cast<std::uint32_t>(r.hidden));
  out.set_stale_cells(static_cast<std::uint32_t>(std::max(0, r.stale_cells)));
  out.set_sight_masks(r.sight_masks);
  out.set_sight_incremental(r.sight_incremental);
  out.set_held_changed(static_cast<std::uint32_t>(std::max(0, r.held_changed)));
  out.set_layout_status(r.layout_status);
  out.set_error(r.error);
}

BackgroundReport from_proto(const v1::BackgroundStatus& r) {
  BackgroundReport out;
  out.running = r.running();
  out.updates = r.updates();
  out.frame = r.frame();
  out.seconds_since_update = r.seconds_since_update();
  out.map_ms = r.map_ms();
  out.projectability_ms = r.projectability_ms();
  out.layout_ms = r.layout_ms();
  out.max_space_ms = r.max_space_ms();
  out.total_ms = r.total_ms();
  out.median_total_ms = r.median_total_ms();
  out.elements = r.elements();
  out.hidden = r.hidden();
  out.stale_cells = static_cast<int>(r.stale_cells());
  out.sight_masks = r.sight_masks();
  out.sight_incremental = r.sight_incremental();
  out.held_changed = static_cast<int>(r.held_changed());
  out.layout_status = r.layout_status();
  out.error = r.error();
  return out;
}

}  // namespace flowput::server
