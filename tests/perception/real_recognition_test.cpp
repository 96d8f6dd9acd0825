// Recognition on real captures from ../shared/data (its README says what each set is), with every
// threshold derived from the frame (perception/scene_recognition.hpp), none tuned for the data.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <cmath>
#include <filesystem>

#include "core/depth_cloud.hpp"
#include "io/surface_sampling.hpp"
#include "perception/cloud_model.hpp"
#include "perception/recognition_pose6.hpp"
#include "perception/scene_recognition.hpp"
#include "sim/shapes.hpp"
#include "sim/simulator.hpp"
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

#ifdef FLOWPUT_HAVE_PCD
// Mean over `a` of the distance to the nearest point of `b`, brute force (the reference: no
// search structure of the code under test).
double mean_nearest(const std::vector<Eigen::Vector3f>& a, const std::vector<Eigen::Vector3f>& b) {
  double sum = 0;
  for (const auto& p : a) {
    float best = std::numeric_limits<float>::infinity();
    for (const auto& q : b) best = std::min(best, (q - p).squaredNorm());
    sum += std::sqrt(best);
  }
  return a.empty() ? 0.0 : sum / static_cast<double>(a.size());
}

Eigen::Vector3f centroid(const std::vector<Eigen::Vector3f>& pts) {
  Eigen::Vector3f c = Eigen::Vector3f::Zero();
  for (const auto& p : pts) c += p;
  return pts.empty() ? c : Eigen::Vector3f(c / static_cast<float>(pts.size()));
}
#endif

// pcl_milk with milk_tutorial_model.pcd as the only model: a one-view cloud of the carton in a
// frame of its own (its up unknown). The 6-DoF resting-pose search (recognition_pose6.hpp) must
// find the carton exactly once, where the cut-out (milk_cropped_from_scene.pcd, the carton's
// points of this capture in its camera frame) says it is, and take neither bottle for it.
TEST(RealRecognition, MilkCartonFromTheTutorialModelWithUnknownUpIsFoundOnTheCutOut) {
#ifndef FLOWPUT_HAVE_PCD
  GTEST_SKIP() << "built without PCL: the PCD reader (io_pcd) is absent, so shared/data's PCD files cannot be read";
#else
  const auto scene_file = kData / "pcl_milk/milk_cartoon_all_small_clorox.pcd";
  const auto model_file = kData / "pcl_milk/milk_tutorial_model.pcd";
  const auto cut_file = kData / "pcl_milk/milk_cropped_from_scene.pcd";
  if (!std::filesystem::exists(scene_file) || !std::filesystem::exists(model_file))
    GTEST_SKIP() << "real data not present at " << scene_file.parent_path() << " (shared/data is absent)";
  const CloudFrame frame = frame_from_cloud(load_pcd(scene_file.string()));
  const SceneSetup setup = prepare_scene(frame);
  ASSERT_TRUE(setup.ok) << setup.reason;

  // The model: its file's frame, no up given; normals away from its centroid (its own camera is
  // unknown), which is outward for the carton's convex corner. Twice: as recorded, and — since
  // this tutorial model turns out to be this capture's own points (see docs/PERCEPTION.md) — made
  // into a stand-in for a second recording: every other point, each moved by Gaussian noise of
  // 1.5 mm per axis (the Kinect v1's σ_z at 0.8 m is 1.3 mm).
  for (const bool resampled : {false, true}) {
    SCOPED_TRACE(resampled ? "every other point, 1.5 mm noise" : "as recorded");
    PointSet model_cloud = load_pcd(model_file.string());
    if (resampled) {
      std::mt19937 rng(7);
      std::normal_distribution<float> noise(0.0f, 0.0015f);
      PointSet q;
      for (size_t i = 0; i < model_cloud.size(); i += 2)
        q.points.push_back(model_cloud.points[i] + Eigen::Vector3f(noise(rng), noise(rng), noise(rng)));
      q.width = static_cast<int>(q.points.size()), q.height = 1;
      model_cloud = std::move(q);
    }
    estimate_normals(model_cloud);
    const UnknownUpConfig cfg = scaled_unknown_up_config(setup);
    std::vector<UnknownUpModel> models;
    models.emplace_back("milk", model_cloud, cfg);
    // ± 3 principal axes and ± the large faces' normals, the duplicates merged.
    EXPECT_GE(models[0].ups().size(), 6u);

    const ModelDatabase empty(setup.top_view);  // no planar models: only the search
    const SceneRecognition rec = recognize_scene(frame, setup, empty);
    const std::vector<UnknownUpObject> objs = recognize_scene_unknown_up(rec, setup, models, cfg);
    ASSERT_FALSE(objs.empty());

    const std::vector<Eigen::Vector3f> cut = load_pcd(cut_file.string()).points;
    const Eigen::Vector3f cut_centre = centroid(cut);
    int found = 0;
    for (const UnknownUpObject& o : objs) {
      if (!o.result.found) continue;
      ++found;
      // Where the carton is: the cluster it was found on is the cut-out's (the detergent and the
      // Clorox bottle, 25 and 30 cm away, are other clusters). 2 cm: the cluster loses the bottom
      // few millimetres to the floor cut and the cut-out's crop is its own.
      const Cluster& c = rec.pre.clusters[static_cast<size_t>(o.cluster)];
      EXPECT_LT((setup.T_camera_table * centroid(c.points_table) - cut_centre).norm(), 0.02f);
      // The part of the posed model the camera faces (normals towards the camera, 1 in 10 points):
      // it must lie on the cut-out. 5 mm: about four times the Kinect v1's σ_z at 0.8 m (1.3 mm)
      // and three pixels (1.5 mm each) — a model off by more than that hangs over the carton's
      // edges; measured 0.4 mm as recorded, 1.0 mm resampled (this tutorial model is, by its
      // numbers, this capture's own points: p99 of its distance to the cut-out 1.3 mm).
      std::vector<Eigen::Vector3f> facing;
      for (size_t i = 0; i < model_cloud.size(); i += 10) {
        const Eigen::Vector3f p = o.T_camera_file * model_cloud.points[i];
        if ((o.T_camera_file.linear() * model_cloud.normals[i]).dot(-p.normalized()) > 0.17f) facing.push_back(p);
      }
      ASSERT_GT(facing.size(), 200u);
      EXPECT_LT(mean_nearest(facing, cut), 0.005);
      // Centroids of what the two clouds share at the found pose (the posed model's points within
      // 1 cm of the cut-out, and the cut-out's within 1 cm of the posed model): the crops differ
      // (13,704 against 12,575 points; the whole facing part's centroid is 8.7 mm from the whole
      // cut-out's), the shared parts do not. 1 cm: a pose off by that along a face leaves the mean
      // distance above small but moves these centroids apart by about as much; measured 2.9 mm as
      // recorded, 3.3 mm resampled (the shared strips' ends differ).
      std::vector<Eigen::Vector3f> posed, shared_model, shared_cut;
      for (size_t i = 0; i < model_cloud.size(); i += 10) posed.push_back(o.T_camera_file * model_cloud.points[i]);
      const auto near_any = [](const Eigen::Vector3f& p, const std::vector<Eigen::Vector3f>& set) {
        return std::any_of(set.begin(), set.end(), [&](const Eigen::Vector3f& q) { return (q - p).squaredNorm() < 1e-4f; });
      };
      for (const auto& p : posed)
        if (near_any(p, cut)) shared_model.push_back(p);
      for (size_t i = 0; i < cut.size(); i += 10)
        if (near_any(cut[i], posed)) shared_cut.push_back(cut[i]);
      ASSERT_GT(shared_model.size(), 200u);
      ASSERT_GT(shared_cut.size(), 200u);
      EXPECT_LT((centroid(shared_model) - centroid(shared_cut)).norm(), 0.01f)
          << centroid(shared_model).transpose() << " vs " << centroid(shared_cut).transpose();
      EXPECT_LE(o.result.score, cfg.max_mean_distance);
      EXPECT_GE(o.result.coverage, cfg.min_coverage);
    }
    EXPECT_EQ(found, 1);
    // Every other cluster (the bottles, clutter on the floor) says why it is not the carton.
    for (const UnknownUpObject& o : objs)
      if (!o.result.found) {
        EXPECT_FALSE(o.result.reason.empty());
      }
  }
#endif
}

// The simulator's frame of `yaml` searched with `shape`'s surface samples (3 mm, with their
// normals) moved into a file frame by T_file_object, as the only model, its up unknown.
struct SimSearch {
  std::vector<UnknownUpObject> objects;
  std::vector<Pose> T_table_object_gt;
  size_t ups = 0;
};
SimSearch search_in_simulator(const std::string& yaml, const std::string& shape, const Pose& T_file_object) {
  const sim::Simulator sim(sim::parse_scenario(yaml, "unknown_up_test", "."));
  const BopFrame f = sim.frame(0);
  PointSet cloud = depth_to_points(f.depth, sim.depth_camera());
  cloud.width = f.depth.width, cloud.height = f.depth.height;
  for (size_t i = 0; i < f.depth.size(); ++i)
    if (!(f.depth.data[i] > 0)) cloud.points[i] = Eigen::Vector3f::Constant(NAN);
  const CloudFrame frame = frame_from_cloud(cloud);
  SceneSetupConfig sc;
  sc.T_camera_table = sim.T_table_camera().inverse();
  const SceneSetup setup = prepare_scene(frame, sc);
  SimSearch out;
  EXPECT_TRUE(setup.ok) << setup.reason;
  if (!setup.ok) return out;
  SurfaceSamplingConfig ss;
  ss.spacing = 0.003;
  const PointSet object = sample_surface(sim::make_shape(shape), ss);
  const UnknownUpConfig cfg = scaled_unknown_up_config(setup);
  std::vector<UnknownUpModel> models;
  models.emplace_back(shape, transformed(object, T_file_object), cfg);
  out.ups = models[0].ups().size();
  const ModelDatabase empty(setup.top_view);
  const SceneRecognition rec = recognize_scene(frame, setup, empty);
  out.objects = recognize_scene_unknown_up(rec, setup, models, cfg);
  out.T_table_object_gt = sim.state_at(f.timestamp_s).T_table_object;
  return out;
}

// The simulator: a shipped model (the toy car, not symmetric) given as a cloud in a random 3-D
// orientation, its up unknown, recognised on the table at its true pose by the same search; the
// relief map likewise.
TEST(RecognitionUnknownUp, ShippedModelInARandomOrientationIsFoundAtItsTruePose) {
  struct Case {
    const char* shape;
    const char* pose;
    Pose T_file_object;
  };
  const Case cases[] = {
      {"toy_car", "[0.08, -0.05, 37.0]",
       make_pose(Eigen::AngleAxisf(2.1f, Eigen::Vector3f(0.3f, -0.5f, 0.8f).normalized()).toRotationMatrix(), {0.4f, -0.2f, 0.1f})},
      {"relief_map", "[-0.1, 0.12, -120.0]",
       make_pose(Eigen::AngleAxisf(-1.3f, Eigen::Vector3f(-0.7f, 0.2f, 0.4f).normalized()).toRotationMatrix(), {-0.3f, 0.5f, 1.0f})},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.shape);
    const SimSearch r =
        search_in_simulator(std::string("frames: 1\nobjects:\n  - {model: ") + c.shape + ", pose: " + c.pose + "}\n", c.shape, c.T_file_object);
    ASSERT_EQ(r.T_table_object_gt.size(), 1u);
    int found = 0;
    for (const UnknownUpObject& o : r.objects) {
      if (!o.result.found) continue;
      ++found;
      const Pose T_table_object = o.result.T_table_file * c.T_file_object;
      // The paper's success criterion (§8.2): 3 mm and 5°; measured 0.5 mm, 0.4° for the car
      // (Kinect v2 noise at 0.95 m).
      EXPECT_LT(translation_distance(T_table_object, r.T_table_object_gt[0]), 0.003f) << T_table_object.matrix();
      EXPECT_LT(rotation_distance(T_table_object, r.T_table_object_gt[0]), 5.0f * static_cast<float>(M_PI) / 180) << T_table_object.matrix();
    }
    EXPECT_EQ(found, 1);
  }
}

// Another object is not taken for the model: a 10 x 6 x 3 cm box searched with the car (14 x 9 x
// 3 cm, about as high, so it passes the height gate and is aligned and scored).
TEST(RecognitionUnknownUp, AnotherShippedShapeIsNotTakenForTheModel) {
  const SimSearch r = search_in_simulator("frames: 1\nobjects:\n  - {model: box_10x6x3, pose: [0.05, 0.02, 20.0]}\n", "toy_car",
                                          make_pose(Eigen::AngleAxisf(0.7f, Eigen::Vector3f::UnitX()).toRotationMatrix(), {0, 0, 0}));
  ASSERT_FALSE(r.objects.empty());
  for (const UnknownUpObject& o : r.objects) {
    EXPECT_FALSE(o.result.found) << o.result.score << " " << o.result.coverage << " " << o.result.overlap;
    EXPECT_FALSE(o.result.reason.empty());
  }
}

// Bad input: a cloud without normals, or too small, is refused with what is wrong.
TEST(RecognitionUnknownUp, CloudWithoutNormalsIsRefused) {
  PointSet p;
  for (int i = 0; i < 50; ++i) p.points.emplace_back(0.001f * static_cast<float>(i), 0, 0);
  EXPECT_THROW(UnknownUpModel("x", p), std::invalid_argument);
  PointSet q;
  q.points = {Eigen::Vector3f::Zero(), Eigen::Vector3f::UnitX()};
  q.normals = {Eigen::Vector3f::UnitZ(), Eigen::Vector3f::UnitZ()};
  EXPECT_THROW(candidate_up_directions(q), std::invalid_argument);
}

}  // namespace
}  // namespace flowput::perception

