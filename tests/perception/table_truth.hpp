#pragma once
// Poses compared the way the pipeline claims them on a table that is not a plane: height above
// the table under the object, not above one plane.
//
// On the real_desk preset the simulator's table top sags and warps (sim::Simulator::
// table_top_height) and objects rest on it, while the camera measures everything through its own
// errors (a warm-up drift of ≈ 1.7 mm, a bias field of ≈ 1 mm, a mount tilt): in the frame of the
// plane the pipeline fits, an object's true plane-frame z is not knowable to the millimetre from
// the depth, only its height above the table there. So a test compares x, y and the rotation in
// the table frames as they are, and z as each side's height above its table under the object: the
// truth's above the simulator's true top, the estimate's above the table model
// (TrackedObject::table_height). On an ideal table both heights are the poses' z (the true top is
// z = 0; the model's height there is noise-sized).
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/depth_cloud.hpp"
#include "core/mesh.hpp"
#include "core/pose.hpp"
#include "perception/pipeline.hpp"
#include "perception/preprocess.hpp"
#include "perception/table_model.hpp"
#include "perception/table_relative.hpp"
#include "sim/simulator.hpp"

namespace flowput::perception::testing {

// The simulator's pose with its z taken above the true table top under the centre of the model's
// footprint (`bounds`: the model's box, object frame).
inline Pose truth_above_table(const sim::Simulator& sim, const Pose& T_table_object, const Aabb& bounds) {
  Pose T = T_table_object;
  const Eigen::Vector3f foot = T * Eigen::Vector3f(bounds.center().x(), bounds.center().y(), 0);
  T.translation().z() -= sim.table_top_height(foot.x(), foot.y());
  return T;
}

// The reported pose with its z taken above the table model under the object.
inline Pose estimate_above_table(const TrackedObject& o) {
  Pose T = o.T_table_object;
  T.translation().z() -= o.table_height;
  return T;
}

// The table as a run of the pipeline knows it, for tests of the stages after it (tracking,
// recognition) fed by hand: perception's table model learned from the scene's first frames
// (objects standing from the start filled in), starting from the recorded table pose as `flowput
// serve` starts from its calibration, and the pose it refined. preprocess() then gives points
// above the table under them, as Perception hands them to recognition and tracking.
struct LearnedTable {
  TableModel model;
  Pose T_table_camera;                 // refined: heights() are above this plane
  std::vector<Eigen::Vector3f> rays;   // pixel_rays of the camera

  explicit LearnedTable(const sim::Simulator& sim, int frames = 10)
      : model(sim.depth_camera()), T_table_camera(sim.T_table_camera()), rays(pixel_rays(sim.depth_camera())) {
    std::vector<DepthImage> depth;
    for (int k = 0; k < frames; ++k) depth.push_back(sim.frame(k).depth);
    std::optional<Pose> T = sim.T_table_camera();
    model.learn(depth, T);
    if (!model.status().ok || !T) throw std::runtime_error("no table model: " + model.status().message);
    T_table_camera = *T;
  }
  // The table under pixel i as the pipeline measures points from it (table_relative.hpp).
  float under(size_t i) const { return model.heights().empty() ? 0.0f : TableUnder{model.heights(), &model}.at(static_cast<int>(i)); }
  PreprocessResult preprocess(const DepthImage& depth, const PreprocessConfig& cfg = {}) const {
    PreprocessScratch scratch;
    PreprocessResult pre = perception::preprocess(depth, rays, T_table_camera, cfg, scratch, model.heights());
    points_above_table(pre, TableUnder{model.heights(), &model});
    return pre;
  }
};

}  // namespace flowput::perception::testing
