#include "server/touch_stage.hpp"

#include <chrono>

namespace flowput::server {

TouchStage::TouchStage(TouchStageConfig cfg) : cfg_(std::move(cfg)), tracker_(cfg_.tracker) {}

void TouchStage::set_camera(const CameraModel& camera, const Pose& T_table_camera) {
  camera_ = touch::ContactCamera::from(camera, T_table_camera);
}

void TouchStage::set_regions(int model_id, touch::RegionSet regions) {
  if (regions.regions.empty()) regions_.erase(model_id);
  else regions_[model_id] = std::move(regions);
}

TouchFrame TouchStage::process(const perception::FrameResult& frame, const perception::ModelDatabase& db, const std::vector<int>& db_model_ids,
                               double time_s) {
  const auto start = std::chrono::steady_clock::now();
  TouchFrame out;
  const touch::ContactResult contacts = touch::find_contacts(frame.bodies, frame.objects, db, camera_, cfg_.contacts);
  out.contacts = static_cast<int>(contacts.contacts.size());
  for (const touch::TouchEvent& e : tracker_.update(contacts.contacts, frame.bodies, time_s)) out.touches.push_back(info(e, db_model_ids));
  out.touch_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return out;
}

TouchInfo TouchStage::info(const touch::TouchEvent& e, const std::vector<int>& db_model_ids) const {
  const touch::TouchContact& c = e.contact;
  TouchInfo t;
  switch (e.phase) {
    case touch::TouchPhase::down: t.phase = TouchPhase::down; break;
    case touch::TouchPhase::move: t.phase = TouchPhase::move; break;
    case touch::TouchPhase::up: t.phase = TouchPhase::up; break;
  }
  t.touch_id = e.touch_id;
  t.body_id = e.body_id;
  t.point_table = e.position_table;
  t.normal_table = c.normal_table;
  if (c.surface == touch::SurfaceKind::object) {
    t.object_id = c.object_id;
    t.model_id = c.model >= 0 && c.model < static_cast<int>(db_model_ids.size()) ? db_model_ids[static_cast<size_t>(c.model)] : 0;
    t.model_name = c.model_name;
    t.point_object = e.position_object;
    const auto r = regions_.find(t.model_id);
    // The region of the contact's own surface point (its nearest sample and triangle decide
    // sample and triangle regions; the smoothed point is not on the surface).
    if (r != regions_.end()) t.region = r->second.region_at(c.point_object, c.sample, c.triangle);
  } else {
    t.point_object = e.position_table;
  }
  t.has_finger = c.has_finger;
  if (c.has_finger) {
    t.finger_tip = c.finger_tip;
    t.finger_dir = c.finger_dir;
  }
  return t;
}

}  // namespace flowput::server
