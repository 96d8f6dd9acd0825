#include "server/proto_convert.hpp"

#include "server/scene_convert.hpp"

#include <cmath>
#include <limits>

#include "server/request_error.hpp"

namespace flowput::server {

namespace v1 = ::flowput::v1;

std::string unit_name(v1::LengthUnit u) {
  switch (u) {
    case v1::CENTIMETRE: return "cm";
    case v1::MILLIMETRE: return "mm";
    case v1::INCH: return "inch";
    case v1::METRE:
    case v1::LENGTH_UNIT_UNSPECIFIED: return "m";
    default: return "unit #" + std::to_string(static_cast<int>(u));  // parse_length_unit refuses it
  }
}

v1::LengthUnit unit_enum(const std::string& name) {
  if (name == "cm") return v1::CENTIMETRE;
  if (name == "mm") return v1::MILLIMETRE;
  if (name == "inch") return v1::INCH;
  return v1::METRE;
}

void to_proto(const Eigen::Vector3f& v, v1::Vec3& out) {
  out.set_x(v.x());
  out.set_y(v.y());
  out.set_z(v.z());
}

void to_proto(const Pose& T, v1::Pose& out) {
  to_proto(Eigen::Vector3f(T.translation()), *out.mutable_translation());
  const Eigen::Quaternionf q(T.linear());
  out.mutable_rotation()->set_w(q.w());
  out.mutable_rotation()->set_x(q.x());
  out.mutable_rotation()->set_y(q.y());
  out.mutable_rotation()->set_z(q.z());
}

Eigen::Vector3f from_proto(const v1::Vec3& v, const std::string& where) {
  if (!std::isfinite(v.x()) || !std::isfinite(v.y()) || !std::isfinite(v.z()))
    throw RequestError(RequestError::Code::invalid_argument, where + ": NaN or infinite coordinate");
  return {static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())};
}

Pose from_proto(const v1::Pose& p, const std::string& where) {
  const Eigen::Vector3f t = from_proto(p.translation(), where + ".translation");
  const auto& r = p.rotation();
  if (!std::isfinite(r.w()) || !std::isfinite(r.x()) || !std::isfinite(r.y()) || !std::isfinite(r.z()))
    throw RequestError(RequestError::Code::invalid_argument, where + ".rotation: NaN or infinite component");
  Eigen::Quaterniond q(r.w(), r.x(), r.y(), r.z());
  if (q.norm() < 1e-6) throw RequestError(RequestError::Code::invalid_argument, where + ".rotation: a zero quaternion is no rotation");
  q.normalize();
  return make_pose(q.toRotationMatrix().cast<float>(), t);
}

void to_proto(const touch::TouchRegion& r, v1::TouchRegion& out) {
  out.set_name(r.name);
  for (int k : r.triangles) out.add_triangles(static_cast<std::uint32_t>(k));
  for (int k : r.samples) out.add_samples(static_cast<std::uint32_t>(k));
  for (const Aabb& b : r.boxes) {
    v1::RegionBox* o = out.add_boxes();
    to_proto(b.min, *o->mutable_min());
    to_proto(b.max, *o->mutable_max());
  }
  for (const touch::RegionSphere& sp : r.spheres) {
    v1::RegionSphere* o = out.add_spheres();
    to_proto(sp.center, *o->mutable_center());
    o->set_radius(sp.radius);
  }
}

touch::TouchRegion from_proto(const v1::TouchRegion& r, const std::string& where) {
  touch::TouchRegion out;
  out.name = r.name();
  const std::string at = where + " '" + r.name() + "'";
  auto index = [&](std::uint32_t k, const char* what) {
    if (k > static_cast<std::uint32_t>(std::numeric_limits<int>::max()))
      throw RequestError(RequestError::Code::invalid_argument, at + ": " + what + " " + std::to_string(k) + " does not exist");
    return static_cast<int>(k);
  };
  for (std::uint32_t k : r.triangles()) out.triangles.push_back(index(k, "triangle"));
  for (std::uint32_t k : r.samples()) out.samples.push_back(index(k, "sample"));
  for (int i = 0; i < r.boxes_size(); ++i) {
    const std::string w = at + ".boxes[" + std::to_string(i) + "]";
    out.boxes.push_back({from_proto(r.boxes(i).min(), w + ".min"), from_proto(r.boxes(i).max(), w + ".max")});
  }
  for (int i = 0; i < r.spheres_size(); ++i) {
    const std::string w = at + ".spheres[" + std::to_string(i) + "]";
    touch::RegionSphere sp;
    sp.center = from_proto(r.spheres(i).center(), w + ".center");
    if (!std::isfinite(r.spheres(i).radius())) throw RequestError(RequestError::Code::invalid_argument, w + ".radius: NaN or infinite");
    sp.radius = static_cast<float>(r.spheres(i).radius());
    out.spheres.push_back(sp);
  }
  return out;
}

namespace {
v1::TouchEvent::Phase phase_enum(TouchPhase p) {
  switch (p) {
    case TouchPhase::down: return v1::TouchEvent::DOWN;
    case TouchPhase::move: return v1::TouchEvent::MOVE;
    case TouchPhase::up: return v1::TouchEvent::UP;
  }
  return v1::TouchEvent::PHASE_UNSPECIFIED;
}
}  // namespace

void to_proto(const TouchInfo& t, v1::TouchEvent& out) {
  out.set_phase(phase_enum(t.phase));
  out.set_touch_id(static_cast<std::uint32_t>(t.touch_id));
  to_proto(t.point_table, *out.mutable_point_table());
  out.set_object_id(static_cast<std::uint32_t>(t.object_id));
  if (t.object_id != 0) to_proto(t.point_object, *out.mutable_point_object());
  to_proto(t.normal_table, *out.mutable_normal_table());
  out.set_region(t.region);
  out.set_element_id(t.element_id);
  if (t.element_pixel) {
    out.mutable_element_pixel()->set_x(t.element_pixel->x());
    out.mutable_element_pixel()->set_y(t.element_pixel->y());
  }
  out.set_body_id(static_cast<std::uint32_t>(t.body_id));
  out.set_model_id(static_cast<std::uint32_t>(t.model_id));
  out.set_model_name(t.model_name);
  if (t.has_finger) {
    to_proto(t.finger_tip, *out.mutable_finger_tip());
    to_proto(t.finger_dir, *out.mutable_finger_direction());
  }
}

v1::Model to_proto(const ModelInfo& m) {
  v1::Model out;
  out.set_id(static_cast<std::uint32_t>(m.id));
  out.set_name(m.name);
  out.set_unit(unit_enum(m.unit));
  to_proto(m.bounds.min, *out.mutable_bounds_min());
  to_proto(m.bounds.max, *out.mutable_bounds_max());
  out.set_triangles(static_cast<std::uint32_t>(m.triangles));
  out.set_vertices(static_cast<std::uint32_t>(m.vertices));
  out.set_symmetric(m.symmetric);
  out.set_source(m.source);
  for (const touch::TouchRegion& r : m.regions.regions) to_proto(r, *out.add_regions());
  return out;
}

namespace {
Eigen::Vector3f vec(const v1::Vec3& v) { return {static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())}; }
Pose pose(const v1::Pose& p) {
  Eigen::Quaterniond q(p.rotation().w(), p.rotation().x(), p.rotation().y(), p.rotation().z());
  if (q.norm() < 1e-9) q = Eigen::Quaterniond::Identity();
  return make_pose(q.normalized().toRotationMatrix().cast<float>(), vec(p.translation()));
}
}  // namespace

ModelInfo from_proto(const v1::Model& m) {
  ModelInfo out;
  out.id = static_cast<int>(m.id());
  out.name = m.name();
  out.unit = unit_name(m.unit());
  out.bounds.min = vec(m.bounds_min());
  out.bounds.max = vec(m.bounds_max());
  out.triangles = m.triangles();
  out.vertices = m.vertices();
  out.symmetric = m.symmetric();
  out.source = m.source();
  out.regions.model = m.name();
  for (const auto& r : m.regions()) {
    touch::TouchRegion t;
    t.name = r.name();
    for (std::uint32_t k : r.triangles()) t.triangles.push_back(static_cast<int>(k));
    for (std::uint32_t k : r.samples()) t.samples.push_back(static_cast<int>(k));
    for (const auto& b : r.boxes()) t.boxes.push_back({vec(b.min()), vec(b.max())});
    for (const auto& sp : r.spheres()) t.spheres.push_back({vec(sp.center()), static_cast<float>(sp.radius())});
    out.regions.regions.push_back(std::move(t));
  }
  return out;
}

TouchInfo from_proto(const v1::TouchEvent& t) {
  TouchInfo out;
  switch (t.phase()) {
    case v1::TouchEvent::MOVE: out.phase = TouchPhase::move; break;
    case v1::TouchEvent::UP: out.phase = TouchPhase::up; break;
    default: out.phase = TouchPhase::down; break;
  }
  out.touch_id = static_cast<int>(t.touch_id());
  out.body_id = static_cast<int>(t.body_id());
  out.point_table = vec(t.point_table());
  out.object_id = static_cast<int>(t.object_id());
  out.model_id = static_cast<int>(t.model_id());
  out.model_name = t.model_name();
  out.point_object = t.has_point_object() ? vec(t.point_object()) : out.point_table;
  out.normal_table = vec(t.normal_table());
  out.region = t.region();
  out.has_finger = t.has_finger_direction();
  if (out.has_finger) {
    out.finger_tip = vec(t.finger_tip());
    out.finger_dir = vec(t.finger_direction());
  }
  out.element_id = t.element_id();
  if (t.has_element_pixel()) out.element_pixel = Eigen::Vector2f(static_cast<float>(t.element_pixel().x()), static_cast<float>(t.element_pixel().y()));
  return out;
}

void to_proto(const ObjectInfo& o, v1::ObjectState& out) {
  out.set_object_id(static_cast<std::uint32_t>(o.object_id));
  out.set_model_id(static_cast<std::uint32_t>(o.model_id));
  out.set_model_name(o.model_name);
  to_proto(o.T_table_object, *out.mutable_t_table_object());
  out.set_confidence(o.confidence);
  out.set_moving(o.moving);
  out.set_ambiguous(o.ambiguous);
  out.set_held(o.held);
}

ObjectInfo from_proto(const v1::ObjectState& o) {
  ObjectInfo out;
  out.object_id = static_cast<int>(o.object_id());
  out.model_id = static_cast<int>(o.model_id());
  out.model_name = o.model_name();
  out.T_table_object = pose(o.t_table_object());
  out.confidence = o.confidence();
  out.moving = o.moving();
  out.ambiguous = o.ambiguous();
  out.held = o.held();
  return out;
}

void to_proto(const Event& e, v1::Event& out) {
  out.Clear();
  out.set_sequence(e.sequence);
  out.set_frame(e.frame);
  out.set_time_s(e.time_s);
  out.set_frame_arrival_unix_ns(e.frame_arrival_unix_ns);
  out.set_publish_unix_ns(e.publish_unix_ns);
  out.set_ready_unix_ns(e.ready_unix_ns);
  switch (e.kind) {
    case EventKind::object_recognised: to_proto(e.object, *out.mutable_object_recognised()->mutable_object()); break;
    case EventKind::object_moved: to_proto(e.object, *out.mutable_object_moved()->mutable_object()); break;
    case EventKind::object_lost:
      to_proto(e.object, *out.mutable_object_lost()->mutable_object());
      out.mutable_object_lost()->set_reason(e.reason);
      break;
    case EventKind::touch: to_proto(e.touch, *out.mutable_touch()); break;
    case EventKind::element_layout: {
      v1::ElementLayout& l = *out.mutable_element_layout();
      l.set_element_id(e.layout.element_id);
      l.mutable_centre_table()->set_x(e.layout.centre.x());
      l.mutable_centre_table()->set_y(e.layout.centre.y());
      l.set_angle(e.layout.angle);
      l.set_scale(e.layout.scale);
      l.set_visible(e.layout.visible);
      l.set_status(e.layout.status);
      l.set_reason(e.layout.reason);
      l.set_layout_update(e.layout.layout_update);
      break;
    }
  }
}

Event from_proto(const v1::Event& e) {
  Event out;
  out.sequence = e.sequence();
  out.frame = e.frame();
  out.time_s = e.time_s();
  out.frame_arrival_unix_ns = e.frame_arrival_unix_ns();
  out.publish_unix_ns = e.publish_unix_ns();
  out.ready_unix_ns = e.ready_unix_ns();
  if (e.has_object_recognised()) {
    out.kind = EventKind::object_recognised;
    out.object = from_proto(e.object_recognised().object());
  } else if (e.has_object_moved()) {
    out.kind = EventKind::object_moved;
    out.object = from_proto(e.object_moved().object());
  } else if (e.has_object_lost()) {
    out.kind = EventKind::object_lost;
    out.object = from_proto(e.object_lost().object());
    out.reason = e.object_lost().reason();
  } else if (e.has_touch()) {
    out.kind = EventKind::touch;
    out.touch = from_proto(e.touch());
  } else if (e.has_element_layout()) {
    const v1::ElementLayout& l = e.element_layout();
    out.kind = EventKind::element_layout;
    out.layout.element_id = l.element_id();
    out.layout.centre = Eigen::Vector2f(static_cast<float>(l.centre_table().x()), static_cast<float>(l.centre_table().y()));
    out.layout.angle = static_cast<float>(l.angle());
    out.layout.scale = static_cast<float>(l.scale());
    out.layout.visible = l.visible();
    out.layout.status = l.status();
    out.layout.reason = l.reason();
    out.layout.layout_update = l.layout_update();
  }
  return out;
}

namespace {
v1::SourceStatus::State state_enum(const SourceReport& r) {
  switch (r.status.state) {
    case sensor::SourceState::running: return r.stalled ? v1::SourceStatus::STALLED : v1::SourceStatus::RUNNING;
    case sensor::SourceState::ended: return v1::SourceStatus::ENDED;
    case sensor::SourceState::failed: return v1::SourceStatus::FAILED;
  }
  return v1::SourceStatus::STATE_UNSPECIFIED;
}
void to_proto(const Timings& t, v1::StageTimings& out) {
  out.set_preprocess_ms(t.preprocess_ms);
  out.set_tracking_ms(t.tracking_ms);
  out.set_recognition_ms(t.recognition_ms);
  out.set_total_ms(t.total_ms);
  out.set_events_ms(t.events_ms);
  out.set_touch_ms(t.touch_ms);
}
Timings timings(const v1::StageTimings& t) {
  return {t.preprocess_ms(), t.tracking_ms(), t.recognition_ms(), t.total_ms(), t.events_ms(), t.touch_ms()};
}
}  // namespace

void to_proto(const RuntimeStatus& s, v1::GetStatusResponse& out) {
  v1::SourceStatus& src = *out.mutable_source();
  src.set_description(s.source.description);
  src.set_state(state_enum(s.source));
  std::string reason = s.source.status.reason;
  if (s.source.stalled) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "no frame for %.1f s", s.source.seconds_since_last_frame);
    reason = buf;
  }
  src.set_reason(reason);
  src.set_last_error(s.source.status.last_error);
  src.set_nominal_frame_rate_hz(s.source.nominal_frame_rate_hz);
  src.set_frames(s.source.status.frames);
  src.set_bad_frames(s.source.status.bad_frames);
  src.set_seconds_since_last_frame(s.source.seconds_since_last_frame);
  out.set_frame_rate_hz(s.frame_rate_hz);
  out.set_frames_processed(s.frames_processed);
  out.set_frames_skipped(s.frames_skipped);
  to_proto(s.last, *out.mutable_last());
  to_proto(s.median, *out.mutable_median());
  for (const ObjectInfo& o : s.objects) to_proto(o, *out.add_objects());
  out.set_subscribers(static_cast<std::uint32_t>(s.subscribers));
  out.set_subscribers_dropped(s.subscribers_dropped);
  out.set_events_published(s.events_published);
  out.set_models(static_cast<std::uint32_t>(s.models));
  out.set_table_known(s.table_known);
  out.set_table_error(s.table_error);
  out.set_calibration_error(s.calibration_error);
  to_proto(s.background, *out.mutable_background());
}

RuntimeStatus from_proto(const v1::GetStatusResponse& s) {
  RuntimeStatus out;
  out.source.description = s.source().description();
  switch (s.source().state()) {
    case v1::SourceStatus::ENDED: out.source.status.state = sensor::SourceState::ended; break;
    case v1::SourceStatus::FAILED: out.source.status.state = sensor::SourceState::failed; break;
    case v1::SourceStatus::STALLED: out.source.stalled = true; [[fallthrough]];
    default: out.source.status.state = sensor::SourceState::running; break;
  }
  out.source.status.reason = s.source().reason();
  out.source.status.last_error = s.source().last_error();
  out.source.status.frames = s.source().frames();
  out.source.status.bad_frames = s.source().bad_frames();
  out.source.nominal_frame_rate_hz = s.source().nominal_frame_rate_hz();
  out.source.seconds_since_last_frame = s.source().seconds_since_last_frame();
  out.frame_rate_hz = s.frame_rate_hz();
  out.frames_processed = s.frames_processed();
  out.frames_skipped = s.frames_skipped();
  out.last = timings(s.last());
  out.median = timings(s.median());
  for (const auto& o : s.objects()) out.objects.push_back(from_proto(o));
  out.subscribers = s.subscribers();
  out.subscribers_dropped = s.subscribers_dropped();
  out.events_published = s.events_published();
  out.models = s.models();
  out.table_known = s.table_known();
  out.table_error = s.table_error();
  out.calibration_error = s.calibration_error();
  out.background = from_proto(s.background());
  return out;
}

}  // namespace flowput::server
