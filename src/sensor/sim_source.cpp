#include "sensor/sim_source.hpp"

#include "core/error.hpp"

namespace flowput::sensor {

SimSource::SimSource(sim::Scenario scenario, SimSourceConfig cfg) : sim_(std::move(scenario)), cfg_(cfg) { pacer_.reset(); }

std::string SimSource::describe() const { return "sim:" + sim_.scenario().name; }

bool SimSource::next(SensorFrame& out) {
  sim::SceneOverrides ov;
  {
    std::lock_guard lock(mutex_);
    if (status_.state != SourceState::running) return false;
    if (cfg_.stop_at_end && index_ >= sim_.num_frames()) {
      status_.state = SourceState::ended;
      status_.reason = "the scenario '" + sim_.scenario().name + "' ended after " + std::to_string(sim_.num_frames()) + " frames";
      return false;
    }
    ov = overrides_;
    if (projector_pending_) {
      sim_.set_projector_image(*projector_pending_);
      projector_pending_.reset();
    }
  }
  const double t = static_cast<double>(index_) / sim_.scenario().fps;
  if (cfg_.real_time) pacer_.wait_until(t);
  sim_.frame(static_cast<int>(index_), ov, frame_);
  out.index = index_;
  out.timestamp_s = frame_.timestamp_s;
  out.camera = frame_.camera;
  if (cfg_.true_table) out.T_table_camera = sim_.T_table_camera();
  else out.T_table_camera.reset();
  std::swap(out.depth, frame_.depth);
  if (cfg_.color) std::swap(out.color, frame_.rgb);
  else out.color = {};
  if (cfg_.ir) std::swap(out.ir, frame_.ir);
  else out.ir = {};
  ++index_;
  std::lock_guard lock(mutex_);
  truth_.image_id = frame_.image_id;
  truth_.timestamp_s = frame_.timestamp_s;
  truth_.camera = frame_.camera;
  truth_.T_camera_world = frame_.T_camera_world;
  truth_.gt = frame_.gt;
  truth_.gt_info = frame_.gt_info;
  truth_.contacts = frame_.contacts;
  ++status_.frames;
  return true;
}

void SimSource::restart() {
  std::lock_guard lock(mutex_);
  index_ = 0;
  status_ = {};
  pacer_.reset();
}

SourceStatus SimSource::status() const {
  std::lock_guard lock(mutex_);
  return status_;
}

BopFrame SimSource::last_frame_truth() const {
  std::lock_guard lock(mutex_);
  return truth_;
}

namespace {
template <typename Specs>
size_t find_named(const Specs& specs, const std::string& name, const char* what) {
  std::string names;
  for (size_t k = 0; k < specs.size(); ++k) {
    if (specs[k].name == name) return k;
    names += (names.empty() ? "" : ", ") + specs[k].name;
  }
  throw InputError("sim", std::string("no ") + what + " named '" + name + "' in the scenario (there are: " + (names.empty() ? "none" : names) + ")");
}
}  // namespace

size_t SimSource::object_index(const std::string& name) const { return find_named(sim_.scenario().objects, name, "object"); }
size_t SimSource::hand_index(const std::string& name) const { return find_named(sim_.scenario().hands, name, "hand"); }

void SimSource::set_object_pose(size_t object, const Pose& T_table_object) {
  if (object >= sim_.scenario().objects.size()) throw std::out_of_range("SimSource: no object " + std::to_string(object));
  std::lock_guard lock(mutex_);
  overrides_.T_table_object[object] = T_table_object;
}

void SimSource::set_hand_pose(size_t hand, const std::optional<sim::HandPose>& pose) {
  if (hand >= sim_.scenario().hands.size()) throw std::out_of_range("SimSource: no hand " + std::to_string(hand));
  std::lock_guard lock(mutex_);
  overrides_.hands[hand] = pose;
}

void SimSource::clear_overrides() {
  std::lock_guard lock(mutex_);
  overrides_ = {};
}

sim::SceneOverrides SimSource::overrides() const {
  std::lock_guard lock(mutex_);
  return overrides_;
}

void SimSource::set_projector_image(const ColorImage& image) {
  std::lock_guard lock(mutex_);
  projector_pending_ = image;
}

}  // namespace flowput::sensor
