#include "calibration/empty_table.hpp"

#include <optional>
#include <string>

#include "core/error.hpp"

namespace flowput::calibration {

namespace {
constexpr const char* kWhere = "empty-table capture";

std::string size_of(const CameraModel& c) { return std::to_string(c.width) + "x" + std::to_string(c.height); }
}  // namespace

perception::TableModel learn_empty_table(const std::vector<sensor::SensorFrame>& frames, Pose& T_table_camera,
                                         const perception::TableModelConfig& cfg) {
  if (frames.empty()) throw InputError(kWhere, "no frames of the empty table");
  const CameraModel& camera = frames.front().camera;
  std::vector<DepthImage> depth;
  depth.reserve(frames.size());
  for (size_t k = 0; k < frames.size(); ++k) {
    const CameraModel& c = frames[k].camera;
    if (c.width != camera.width || c.height != camera.height)
      throw InputError(kWhere, "frame " + std::to_string(k) + " is " + size_of(c) + ", the first " + size_of(camera) +
                                   ": the camera changed during the capture");
    depth.push_back(frames[k].depth);
  }
  perception::TableModelConfig c = cfg;
  c.enabled = true;
  // Every captured frame is learned from (the model averages them), not only the first learn_frames.
  c.learn_frames = std::max(cfg.learn_frames, static_cast<int>(frames.size()));
  perception::TableModel model(camera, c);
  std::optional<Pose> T = T_table_camera;
  model.learn(depth, T);
  const perception::TableStatus& s = model.status();
  if (s.state != perception::TableState::ready || !s.ok)
    throw InputError(kWhere, "no table model from " + std::to_string(frames.size()) + " frames: " +
                                 (s.message.empty() ? std::string("the table was not learned") : s.message));
  if (T) T_table_camera = *T;
  return model;
}

}  // namespace flowput::calibration
