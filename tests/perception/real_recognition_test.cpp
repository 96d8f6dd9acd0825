// Recognition on real captures from ../shared/data (its README says what each set is), with every
// threshold derived from the frame (perception/scene_recognition.hpp), none tuned for the data.
#include <gtest/gtest.h>

#include <filesystem>

#include "perception/cloud_model.hpp"
#include "perception/scene_recognition.hpp"
#ifdef FLOWPUT_HAVE_PCD
#include "io/pcd_io.hpp"
#endif

namespace flowput::perception {
namespace {

const std::filesystem::path kData = FLOWPUT_SHARED_DATA_DIR;

// pcl_milk: a Kinect v1 capture of a milk carton, a detergent and a Clorox bottle on a floor
// (0.5-2 m). milk_cropped_from_scene.pcd is the carton's points cut out of this very capture, in
// the camera frame: as a model, its true pose in the scene is the identity.
TEST(RealRecognition, MilkCartonCutFromTheSceneIsFoundAtTheIdentity) {
#ifndef FLOWPUT_HAVE_PCD
  GTEST_SKIP() << "built without PCL: the PCD reader (io_pcd) is absent, so shared/data's PCD files cannot be read";
#else
  const auto scene_file = kData / "pcl_milk/milk_cartoon_all_small_clorox.pcd";
  const auto model_file = kData / "pcl_milk/milk_cropped_from_scene.pcd";
  if (!std::filesystem::exists(scene_file)) GTEST_SKIP() << "real data not present at " << scene_file << " (shared/data is absent)";
  const CloudFrame frame = frame_from_cloud(load_pcd(scene_file.string()));
  // The PCD stores an organised 640x480 Kinect v1 cloud: the fitted intrinsics are the Kinect's
  // (f = 525 px, principal point at the centre; half a pixel of convention aside).
  EXPECT_NEAR(frame.camera.fx, 525.0, 1.0);
  EXPECT_NEAR(frame.camera.cx, 319.5, 1.0);
  const SceneSetup setup = prepare_scene(frame);
  ASSERT_TRUE(setup.ok) << setup.reason;
  // The floor's residual is the Kinect v1's noise at these depths (σ_z ≈ 1.3 mm at 0.74 m,
  // 5.7 mm at 1.9 m), so a few millimetres, and it is the larger part of the frame.
  EXPECT_LT(setup.plane.rms, 0.005f);
  EXPECT_GT(setup.plane.inlier_share, 0.5f);

  // The model: the cut-out points, up = the floor's normal (they are in this camera's frame),
  // normals estimated facing the camera.
  PointSet cloud = load_pcd(model_file.string());
  NormalEstimationConfig nc;
  nc.viewpoint = Eigen::Vector3f::Zero();
  estimate_normals(cloud, nc);
  const Pose T_rest_file = resting_frame(cloud.points, setup.T_camera_table.linear().col(2));
  ModelDatabase db(setup.top_view);
  db.add(model_from_cloud("milk", transformed(cloud, T_rest_file)));

  const SceneRecognition rec = recognize_scene(frame, setup, db);
  int found = 0;
  for (const auto& o : rec.clusters) {
    if (!o.recognition.found) continue;
    ++found;
    const Pose T_camera_file = o.T_camera_object * T_rest_file;
    // The same points, so only the pipeline's own error remains: the table cut takes the bottom
    // few millimetres of the cluster, the model is resampled at 2 mm from surfels. 3 mm and 1°
    // are about two pixels at 0.74 m and the paper's 3 mm success criterion (§8.2).
    EXPECT_LT(T_camera_file.translation().norm(), 0.003f) << T_camera_file.matrix();
    EXPECT_LT(rotation_distance(T_camera_file, Pose::Identity()), 1.0f * static_cast<float>(M_PI) / 180) << T_camera_file.matrix();
    EXPECT_LT(o.recognition.score, setup.recognition.max_mean_distance);
  }
  // The carton once; neither bottle (each about the carton's size) is taken for it.
  EXPECT_EQ(found, 1);
#endif
}

}  // namespace
}  // namespace flowput::perception
