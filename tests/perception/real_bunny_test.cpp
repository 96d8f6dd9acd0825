// The bunny of ../shared/data/tx_bunny_desk: six Azure Kinect clouds (unorganised, grid-
// subsampled to ~4 mm) of a ~15 cm bunny on a desk at 0.5-0.7 m, and a mesh of only its
// camera-facing half (stanford_bunny_cam.obj). Recognised from the mesh in frame 0 and followed
// across the six frames (perception/cloud_recognition.hpp). There is no ground truth, so the
// tests check what can be checked: the fit's residual against the scene, the share of the model
// the scene explains, tracking against recognition from scratch, that nothing else on the desk
// is taken for the bunny, the motion the data's README describes, and that wrong poses fail.
#include <gtest/gtest.h>

#include <filesystem>

#include "core/error.hpp"
#include "io/cloud_io.hpp"
#include "io/mesh_io.hpp"
#include "perception/cloud_recognition.hpp"

namespace flowput::perception {
namespace {

const std::filesystem::path kDir = std::filesystem::path(FLOWPUT_SHARED_DATA_DIR) / "tx_bunny_desk";
const char* const kFrames[] = {"model_10_2020-03-03_10-57-44_pc.ply", "model_11_2020-03-03_10-57-44_pc.ply",
                               "model_12_2020-03-03_10-57-44_pc.ply", "model_13_2020-03-03_10-57-44_pc.ply",
                               "model_14_2020-03-03_10-57-44_pc.ply", "model_15_2020-03-03_10-57-44_pc.ply"};
constexpr float kDeg = static_cast<float>(M_PI) / 180;

bool have_data() { return std::filesystem::exists(kDir / kFrames[0]) && std::filesystem::exists(kDir / "stanford_bunny_cam.obj"); }
#define SKIP_WITHOUT_DATA() \
  if (!have_data()) GTEST_SKIP() << "real data not present at " << kDir << " (shared/data is absent)"

const PartialModel& bunny() {
  static const PartialModel m(ObjectModel("bunny", load_mesh((kDir / "stanford_bunny_cam.obj").string())));
  return m;
}

// Every cluster's outcome, for failure messages.
std::string outcomes(const PartialRecognition& r) {
  std::string t;
  for (const auto& c : r.clusters)
    t += "\n  cluster " + std::to_string(c.cluster) + ": share " + std::to_string(c.best.inlier_share) + " rms " +
         std::to_string(c.best.inlier_rms) + " unexplained " + std::to_string(c.best.unexplained_share) + " below " +
         std::to_string(c.best.below_share) + " visible " + std::to_string(c.best.visible_share) + " " + c.best.reason;
  return t;
}

CloudScene frame(int i) { return segment_cloud(load_ply_cloud((kDir / kFrames[i]).string()).points); }

// Frame 0 and its recognition from scratch, shared by the tests (recognition takes seconds).
struct FrameZero {
  CloudScene scene = frame(0);
  PartialRecognition recognition = recognize_partial(scene, bunny());
};
const FrameZero& frame_zero() {
  static const FrameZero f;
  return f;
}

TEST(RealBunny, TheDeskIsFoundAndTheBunnyIsOneOfItsClusters) {
  SKIP_WITHOUT_DATA();
  const CloudScene& s = frame_zero().scene;
  ASSERT_TRUE(s.ok) << s.reason;
  // The clouds were grid-subsampled: the spacing is the grid's (a few mm), and the desk is the
  // larger half of the points. Its residual is the Azure Kinect's noise at 0.5-1.3 m plus the
  // subsampling (a few mm at most).
  EXPECT_GT(s.spacing, 0.002f);
  EXPECT_LT(s.spacing, 0.008f);
  EXPECT_GT(s.plane.inlier_share, 0.4f);
  EXPECT_LT(s.plane.rms, 0.004f);
  // The bunny (~15 cm wide and tall) is a cluster of its own: the bunny's fit lies on one
  // cluster whose top view is bunny-sized.
  ASSERT_GE(s.clusters.size(), 2u);
  const PartialRecognition& r = frame_zero().recognition;
  ASSERT_TRUE(r.best.found) << r.best.reason << outcomes(r);
  const CloudCluster& c = s.clusters[static_cast<size_t>(r.best.cluster)];
  const Eigen::Vector2f size = c.extent_max - c.extent_min;
  EXPECT_GT(size.minCoeff(), 0.08f);
  EXPECT_LT(size.maxCoeff(), 0.20f);
  EXPECT_GT(c.height, 0.10f);
  EXPECT_LT(c.height, 0.20f);
}

TEST(RealBunny, RecognisedInFrameZeroAndFollowedAcrossTheSixFrames) {
  SKIP_WITHOUT_DATA();
  const PartialModel& m = bunny();
  Pose previous = Pose::Identity();
  std::vector<Eigen::Vector3f> centres;
  for (int i = 0; i < 6; ++i) {
    SCOPED_TRACE(kFrames[i]);
    const CloudScene s = i == 0 ? CloudScene() : frame(i);
    const CloudScene& scene = i == 0 ? frame_zero().scene : s;
    ASSERT_TRUE(scene.ok) << scene.reason;
    // Frame 0: follow_partial without a previous pose is recognize_partial (its result is shared).
    FollowStep step;
    if (i == 0) {
      step.fit = frame_zero().recognition.best;
      step.recognised = step.fit.found;
    } else {
      step = follow_partial(scene, m, &previous);
    }
    ASSERT_TRUE(step.fit.found) << step.fit.reason;
    // Frame 0 has no previous pose: recognised from the mesh. Every later one: tracked (the
    // bunny moves a few cm, inside the 5 cm first cut-off), no fall-back to recognition needed.
    EXPECT_EQ(step.tracked, i > 0);
    // Model -> scene residual: RMS point-to-plane distance of the explained model points to
    // the scene's surface. The Azure Kinect's depth noise at 0.6 m is ~1-1.5 mm, the desk fit
    // leaves 2-3 mm (which includes the subsampling's quantisation), and the mesh is the
    // Stanford bunny, not a scan of this print: 3 mm allows all of it; measured 1.6-2.0 mm.
    EXPECT_LT(step.fit.inlier_rms, 0.003f);
    // Share of the model's camera-facing points above the desk cut with scene surface within
    // 5 mm: the rest is what this camera cannot see of the mesh's view (self-occlusion between
    // ears and head, grazing sides); measured 0.87-0.94.
    EXPECT_GE(step.fit.inlier_share, 0.8f);
    // The scene inside the model's box lies on the model (the bunny's back half is outside the
    // box of its front half): measured 5-6 % off it.
    EXPECT_LT(step.fit.unexplained_share, 0.15f);

    // Recognition of the same frame from scratch finds the same pose, and only the bunny: no
    // other desk object (a monitor base, a keyboard, a phone) is reported as the bunny.
    const PartialRecognition r = i == 0 ? frame_zero().recognition : recognize_partial(scene, m);
    ASSERT_TRUE(r.best.found) << r.best.reason << outcomes(r);
    int found = 0;
    for (const auto& c : r.clusters) found += c.best.found;
    EXPECT_EQ(found, 1);
    // 5 mm / 3 deg: the two ICPs end in the same minimum up to its flatness along the bunny's
    // smooth surface with ~4 mm sampling; measured <= 0.5 mm / 0.4 deg.
    const Pose& a = step.fit.T_camera_object;
    const Pose& b = r.best.T_camera_object;
    EXPECT_LT(((a * m.centre) - (b * m.centre)).norm(), 0.005f);
    EXPECT_LT(rotation_distance(a, b), 3 * kDeg);

    // The bunny sits on the desk. Not all of the mesh is above it: 10-14 % of its samples end
    // more than 5 mm under the fitted desk (the mesh is the Stanford bunny, not a scan of this
    // print); a fit sunk into the desk (to a flat object) has far more.
    EXPECT_LT(step.fit.below_share, 0.2f);
    centres.push_back(a * m.centre);
    previous = a;
  }
  // The README: "between frames the bunny (and slightly the camera) moves by a few cm".
  // Measured 3-6 cm per frame; a wrong pose somewhere (a flip, another object) would jump by
  // ~10 cm or more.
  for (size_t i = 1; i < centres.size(); ++i) {
    const float d = (centres[i] - centres[i - 1]).norm();
    EXPECT_GT(d, 0.005f) << "frame " << i;
    EXPECT_LT(d, 0.08f) << "frame " << i;
  }
}

TEST(RealBunny, WrongPosesAreRejected) {
  SKIP_WITHOUT_DATA();
  const PartialModel& m = bunny();
  const CloudScene& s = frame_zero().scene;
  const PartialRecognition& r = frame_zero().recognition;
  ASSERT_TRUE(r.best.found) << r.best.reason << outcomes(r);
  const Pose T = r.best.T_camera_object;
  // The score must fall when the pose is wrong, not only fitness-like counts: 2 cm sideways,
  // 20 deg about the desk normal, upside down about the view axis.
  const Eigen::Vector3f N = s.T_camera_table.linear().col(2);
  const Eigen::Vector3f c = T * m.centre;
  std::vector<Pose> wrong;
  Pose shifted = T;
  shifted.translation() += 0.02f * s.T_camera_table.linear().col(0);
  wrong.push_back(shifted);
  for (const auto& [axis, angle] : {std::pair{N, 20 * kDeg}, std::pair{Eigen::Vector3f(T.linear() * m.view), 180 * kDeg}}) {
    Pose turn = Pose::Identity();
    turn.linear() = Eigen::AngleAxisf(angle, axis).toRotationMatrix();
    turn.translation() = c - turn.linear() * c;
    wrong.push_back(turn * T);
  }
  for (const Pose& W : wrong) {
    const PartialFit f = score_partial(s, m, W);
    EXPECT_FALSE(f.found) << "share " << f.inlier_share << " rms " << f.inlier_rms << " unexplained " << f.unexplained_share;
    EXPECT_FALSE(f.reason.empty());
  }
}

TEST(RealBunny, BadCloudsGiveAReasonNotACrash) {
  PointSet few;
  for (int i = 0; i < 50; ++i) few.points.emplace_back(0.01f * static_cast<float>(i), 0, 1);
  try {
    segment_cloud(few);
    FAIL() << "no InputError for 50 points";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("50"), std::string::npos) << e.what();
  }
  // A cloud with no plane (points scattered in a ball): not ok, with the reason; recognition on
  // it finds nothing.
  PointSet ball;
  std::uint32_t x = 12345;
  auto rnd = [&x] { return (x = x * 1664525u + 1013904223u) / 4294967296.0f - 0.5f; };
  for (int i = 0; i < 3000; ++i) ball.points.emplace_back(rnd(), rnd(), 1 + rnd());
  const CloudScene s = segment_cloud(ball);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.reason.find("desk"), std::string::npos) << s.reason;
  if (have_data()) {
    EXPECT_FALSE(recognize_partial(s, bunny()).best.found);
  }
}

}  // namespace
}  // namespace flowput::perception
