// recognize_scene on a simulated frame: every tangible of cluttered_table found at its ground
// truth, the clutter (keyboard, mug, pen) not taken for any of them, with the table plane given
// and with it fitted to the frame.
#include <gtest/gtest.h>

#include "core/depth_cloud.hpp"
#include "perception/scene_recognition.hpp"
#include "sim/simulator.hpp"

namespace flowput::perception {
namespace {

TEST(SceneRecognition, FindsEveryTangibleOfTheClutteredTableAtItsGroundTruth) {
  const sim::Simulator sim(sim::load_scenario(sim::resolve_scenario("cluttered_table")));
  const BopFrame f = sim.frame(0);
  const sim::SceneState gt = sim.state_at(f.timestamp_s);
  // The depth image as a camera-frame organised cloud, the way a capture arrives.
  PointSet cloud = depth_to_points(f.depth, sim.depth_camera());
  cloud.width = f.depth.width, cloud.height = f.depth.height;
  for (size_t i = 0; i < f.depth.size(); ++i)
    if (!(f.depth.data[i] > 0)) cloud.points[i] = Eigen::Vector3f::Constant(NAN);
  const CloudFrame frame = frame_from_cloud(cloud);
  for (const bool fitted : {false, true}) {
    SCOPED_TRACE(fitted ? "table fitted to the frame" : "table given");
    SceneSetupConfig cfg;
    if (!fitted) cfg.T_camera_table = sim.T_table_camera().inverse();
    const SceneSetup setup = prepare_scene(frame, cfg);
    ASSERT_TRUE(setup.ok) << setup.reason;
    ModelDatabase db(setup.top_view);
    for (size_t k = 0; k < sim.object_models().size(); ++k) db.add(ObjectModel(sim.scenario().objects[k].name, sim.object_models()[k]));
    const SceneRecognition rec = recognize_scene(frame, setup, db);
    std::vector<int> found(db.size(), 0);
    for (const auto& o : rec.clusters) {
      if (!o.recognition.found) continue;
      const auto k = static_cast<size_t>(o.recognition.model);
      ++found[k];
      const Pose T_table_object = sim.T_table_camera() * o.T_camera_object;
      // Kinect v2 noise at 0.95 m on a still object: the paper's 3 mm success criterion (§8.2);
      // the square piece may come out turned by a multiple of 90°, so only its position counts.
      EXPECT_LT(translation_distance(T_table_object, gt.T_table_object[k]), 0.003f) << db.model(k).name();
      if (db.candidate_yaws(k).size() != 4) {
        EXPECT_LT(rotation_distance(T_table_object, gt.T_table_object[k]), 0.035f) << db.model(k).name();  // 2°
      }
    }
    for (size_t k = 0; k < db.size(); ++k) EXPECT_EQ(found[k], 1) << db.model(k).name();
  }
}

}  // namespace
}  // namespace flowput::perception
