// flowput scan's Scanner (perception/scan.hpp) on the simulator: the toy car of
// scenarios/scan_toy_car.yaml, turned and laid on its sides, scanned and compared with its true
// mesh; the rests found; the global re-alignment measured against the ground truth; the roof view
// of scan_toy_car_underside deferred, retried and left out; the scanned model then recognised
// and tracked in other scenes against their ground truth; bad input (no object, empty frames,
// several objects, wrong sizes).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "core/depth_cloud.hpp"
#include "core/error.hpp"
#include "io/cloud_io.hpp"
#include "perception/cloud_model.hpp"
#include "perception/pipeline.hpp"
#include "perception/scan.hpp"
#include "perception/scene_recognition.hpp"
#include "sim/simulator.hpp"

namespace flowput::perception {
namespace {

struct Scanned {
  ScanResult result;
  std::vector<ScanFrameResult> frames;
  std::vector<Pose> T_model_table_gt;  // per frame, from the ground truth
  std::vector<ScanFrameResult> at_truth;  // per frame: Scanner::evaluate at the true pose (before the frame is added)
  Pose T_mesh_rest;  // the scan's resting frame in the true mesh's frame (from the ground truth)
  TriangleMesh mesh;
};

Scanned scan_scenario(const std::string& scenario, const ScanConfig& cfg = {}) {
  Scanned out;
  const sim::Simulator sim(sim::load_scenario(sim::resolve_scenario(scenario)));
  Scanner scanner(sim.depth_camera(), sim.T_table_camera(), cfg);
  Pose T_table_object_first = Pose::Identity();
  bool first = true;
  for (int i = 0; i < sim.num_frames(); ++i) {
    const BopFrame f = sim.frame(i);
    const Pose T_table_object = sim.state_at(f.timestamp_s).T_table_object[0];
    out.T_model_table_gt.push_back(T_table_object_first * T_table_object.inverse());
    out.at_truth.push_back(first ? ScanFrameResult{} : scanner.evaluate(f.depth, out.T_model_table_gt.back()));
    out.frames.push_back(scanner.add_frame(f.depth));
    if (first && out.frames.back().fused()) {
      T_table_object_first = T_table_object;
      out.T_model_table_gt.back() = Pose::Identity();
      first = false;
    }
  }
  out.result = scanner.finish();
  // The model frame is the first fused view's table frame: the mesh sits there at the first
  // frame's ground-truth pose.
  out.T_mesh_rest = T_table_object_first.inverse() * out.result.T_rest_model.inverse();
  out.mesh = sim.object_models()[0];
  return out;
}

// One scan of scan_toy_car, shared by the tests (it takes a few seconds).
const Scanned& toy_car_scan() {
  static const Scanned s = scan_scenario("scan_toy_car");
  return s;
}

ScanComparison compared(const Scanned& s) {
  std::vector<Eigen::Vector3f> in_mesh;
  for (const auto& p : s.result.cloud.points) in_mesh.push_back(s.T_mesh_rest * p);
  return compare_scan(in_mesh, s.mesh, 0.0005f, 0.003f, -0.5f);
}

TEST(Scan, ToyCarFromItsRestsMatchesTheTrueMeshWithin2mm) {
  const Scanned& s = toy_car_scan();
  int relocated = 0, skipped = 0;
  for (size_t i = 0; i < s.frames.size(); ++i) {
    const auto& f = s.frames[i];
    if (f.status == ScanFrameStatus::tracked) continue;
    std::printf("gt err %.2f mm %.2f deg | ", translation_distance(f.T_model_table, s.T_model_table_gt[i]) * 1e3,
                rotation_distance(f.T_model_table, s.T_model_table_gt[i]) * 57.3);
    relocated += f.status == ScanFrameStatus::relocated;
    skipped += !f.fused();
    std::printf("%-10s pts %5d overlap %.2f fs %.3f rms %.2f mm hyps %d %.1f ms %s\n", to_string(f.status), f.points, f.overlap, f.free_space,
                f.rms * 1e3, f.hypotheses, f.time_ms, f.reason.c_str());
  }
  const ScanComparison c = compared(s);
  std::printf("views %d relocations %d rests %d cells %d removed %d points %zu\n", s.result.views, s.result.relocations, s.result.rests,
              s.result.cells, s.result.removed_outliers, s.result.cloud.size());
  std::printf("accuracy %.2f mm (p95 %.2f) completeness %.2f mm chamfer %.2f mm coverage %.1f %%\n", c.accuracy * 1e3, c.accuracy_p95 * 1e3,
              c.completeness * 1e3, c.chamfer * 1e3, c.coverage * 100);
  EXPECT_LE(c.chamfer, 0.002f);
  EXPECT_EQ(skipped, 0);
}

// The rests: frames in which the object did not move share one, a turn or a new side starts the
// next. Against the scenario: its ten rests, and two frames share a rest exactly when their
// ground-truth poses are equal.
TEST(Scan, FramesOfOneRestAreGroupedAndTheTurnsSeparate) {
  const Scanned& s = toy_car_scan();
  EXPECT_EQ(s.result.rests, 10);
  ASSERT_EQ(s.result.view_poses.size(), s.frames.size());
  for (size_t a = 0; a + 1 < s.result.view_poses.size(); ++a) {
    const ScanView& u = s.result.view_poses[a];
    const ScanView& v = s.result.view_poses[a + 1];
    const bool same_gt = translation_distance(s.T_model_table_gt[static_cast<size_t>(u.frame)], s.T_model_table_gt[static_cast<size_t>(v.frame)]) < 1e-5f &&
                         rotation_distance(s.T_model_table_gt[static_cast<size_t>(u.frame)], s.T_model_table_gt[static_cast<size_t>(v.frame)]) < 1e-4f;
    EXPECT_EQ(u.rest == v.rest, same_gt) << "frames " << u.frame << " and " << v.frame;
  }
  // Global re-alignment off (the default): each view is fused where add_frame aligned it.
  for (const auto& v : s.result.view_poses) EXPECT_TRUE(v.T_model_table.isApprox(v.T_model_table_sequential)) << "frame " << v.frame;
}

// The global re-alignment (3 rounds), measured: each view's pose error against the ground truth
// before and after, printed. What it does to the views is a measurement, not a promise (on this
// scenario it moves them slightly away from the truth, docs/SCAN.md); what must hold: the first
// rest stays (it defines the frame), every correction is within the refinement bounds
// (global_max_rotation_deg, and 2 × global_max_shift at the table-frame origin ≈ 32 cm from the
// car: a rotation within the bound moves it by at most that lever arm × angle), and the scan
// stays within the 2 mm target.
TEST(Scan, GlobalRealignmentStaysARefinementAndKeepsTheScanWithin2mm) {
  ScanConfig cfg;
  cfg.global_rounds = 3;
  const Scanned s = scan_scenario("scan_toy_car", cfg);
  double before = 0, after = 0;
  for (const auto& v : s.result.view_poses) {
    const Pose& gt = s.T_model_table_gt[static_cast<size_t>(v.frame)];
    const float rb = rotation_distance(v.T_model_table_sequential, gt) * 57.2958f, ra = rotation_distance(v.T_model_table, gt) * 57.2958f;
    before += rb, after += ra;
    std::printf("frame %2d rest %2d: %.2f deg -> %.2f deg\n", v.frame, v.rest, rb, ra);
    const float correction = rotation_distance(v.T_model_table, v.T_model_table_sequential);
    EXPECT_LE(correction * 57.2958f, cfg.global_max_rotation_deg + 1e-3f) << "frame " << v.frame;
    EXPECT_LE(translation_distance(v.T_model_table, v.T_model_table_sequential), cfg.global_max_shift + 0.35f * correction) << "frame " << v.frame;
    if (v.rest == 0) {
      EXPECT_TRUE(v.T_model_table.isApprox(v.T_model_table_sequential)) << "frame " << v.frame;
    }
  }
  std::printf("mean view rotation error %.2f -> %.2f deg, %d corrections\n", before / s.result.view_poses.size(), after / s.result.view_poses.size(),
              s.result.global_corrections);
  EXPECT_GT(s.result.global_corrections, 0);
  const ScanComparison c = compared(s);
  std::printf("chamfer %.2f mm\n", c.chamfer * 1e3);
  EXPECT_LE(c.chamfer, 0.002f);
}

// The retry path that fuses: with min_overlap out of reach (1.01) add_frame cannot place the
// views laid on a side and defers them (the later frames of each rest join it without a
// search); finish() retries them against the model of all other views (retry_min_overlap 0.3)
// and fuses them. Their poses against the ground truth: within 8°, the bound the sequential scan
// keeps (its worst view, laid on its +y side, is 5.4° off; the retry aligns against the same
// surfaces), and the scan within 2 mm.
TEST(Scan, DeferredViewsAreFusedByTheRetryAtTheGroundTruth) {
  ScanConfig cfg;
  cfg.min_overlap = 1.01f;
  const Scanned s = scan_scenario("scan_toy_car", cfg);
  int deferred_frames = 0;
  for (const auto& f : s.frames) deferred_frames += f.status == ScanFrameStatus::deferred;
  EXPECT_EQ(deferred_frames, 7);  // frames 33-36 and 37-39
  EXPECT_EQ(s.result.deferred, 7);
  EXPECT_EQ(s.result.deferred_fused, 7) << s.result.deferred_reason;
  EXPECT_EQ(s.result.views, 40);
  EXPECT_EQ(s.result.rests, 10);
  for (const auto& v : s.result.view_poses) {
    if (!v.deferred) continue;
    const float err = rotation_distance(v.T_model_table, s.T_model_table_gt[static_cast<size_t>(v.frame)]) * 57.2958f;
    std::printf("frame %d (deferred, rest %d): %.2f deg\n", v.frame, v.rest, err);
    EXPECT_LT(err, 8.0f) << "frame " << v.frame;
  }
  EXPECT_LE(compared(s).chamfer, 0.002f);
}

// The car laid on its roof at the end (scan_toy_car_underside): no pose explains that view (its
// flat underside is new), so its frames are deferred, retried in finish() against the model of
// all other views, and — as only ≈ 15 % of the view lies on that model even at its true pose,
// under retry_min_overlap — left out with a reason instead of fused at a wrong pose (the best
// overlap, 73 %, is the car upright: 180° off). The rest of the scan is as good as without it.
TEST(Scan, RoofViewIsDeferredRetriedAndLeftOutWhenNoPoseExplainsIt) {
  const Scanned s = scan_scenario("scan_toy_car_underside");
  ASSERT_EQ(s.frames.size(), 45u);
  for (size_t i = 41; i < 45; ++i) {  // the roof rest (frames 0-40: scan_toy_car's ten rests)
    EXPECT_EQ(s.frames[i].status, ScanFrameStatus::deferred) << "frame " << i << ": " << s.frames[i].reason;
    // Why: the true pose explains too little of it.
    std::printf("frame %zu at the true pose: overlap %.2f free space %.3f\n", i, s.at_truth[i].overlap, s.at_truth[i].free_space);
    EXPECT_LT(s.at_truth[i].overlap, ScanConfig{}.retry_min_overlap) << "frame " << i;
  }
  EXPECT_EQ(s.result.deferred, 4);
  EXPECT_EQ(s.result.deferred_fused, 0);
  EXPECT_NE(s.result.deferred_reason.find("no pose explains"), std::string::npos) << s.result.deferred_reason;
  EXPECT_EQ(s.result.views, 41);
  for (const auto& v : s.result.view_poses) EXPECT_LT(v.frame, 41);
  EXPECT_LE(compared(s).chamfer, 0.002f);
}

// The scan as a model (written to PLY and read back, as `flowput scan` and `--model` do):
// recognised in the cluttered table (a new scene: other pose, clutter, other tangibles) at the
// ground truth within the recognition tests' tolerance, 3 mm / 2°.
TEST(Scan, ScannedModelIsRecognisedInANewSceneAtTheGroundTruth) {
  const Scanned& s = toy_car_scan();
  const std::string file = (std::filesystem::temp_directory_path() / "flowput_scan_test_car.ply").string();
  save_ply_cloud(file, s.result.cloud);
  const PlyCloud back = load_ply_cloud(file);
  std::filesystem::remove(file);
  ASSERT_EQ(back.faces, 0u);
  ASSERT_EQ(back.points.size(), s.result.cloud.size());
  ASSERT_TRUE(back.points.has_normals());
  EXPECT_EQ(back.points.points[7], s.result.cloud.points[7]);  // float32 written and read: exact

  const sim::Simulator sim(sim::load_scenario(sim::resolve_scenario("cluttered_table")));
  const BopFrame f = sim.frame(0);
  const sim::SceneState gt = sim.state_at(f.timestamp_s);
  PointSet cloud = depth_to_points(f.depth, sim.depth_camera());
  cloud.width = f.depth.width, cloud.height = f.depth.height;
  for (size_t i = 0; i < f.depth.size(); ++i)
    if (!(f.depth.data[i] > 0)) cloud.points[i] = Eigen::Vector3f::Constant(NAN);
  const CloudFrame frame = frame_from_cloud(cloud);
  SceneSetupConfig cfg;
  cfg.T_camera_table = sim.T_table_camera().inverse();
  const SceneSetup setup = prepare_scene(frame, cfg);
  ASSERT_TRUE(setup.ok) << setup.reason;
  ModelDatabase db(setup.top_view);
  // The other tangibles from their meshes, the car only from the scan.
  size_t car = 0;
  for (size_t k = 0; k < sim.object_models().size(); ++k) {
    if (sim.scenario().objects[k].model == "toy_car") {
      car = k;
      db.add(model_from_cloud("scanned_car", back.points));
    } else {
      db.add(ObjectModel(sim.scenario().objects[k].name, sim.object_models()[k]));
    }
  }
  const SceneRecognition rec = recognize_scene(frame, setup, db);
  int found = 0;
  for (const auto& o : rec.clusters) {
    if (!o.recognition.found || db.model(static_cast<size_t>(o.recognition.model)).name() != "scanned_car") continue;
    ++found;
    // The scan's frame in the true mesh's frame is known from the scan's ground truth.
    const Pose T_table_scan = sim.T_table_camera() * o.T_camera_object;
    const Pose T_table_scan_gt = gt.T_table_object[car] * s.T_mesh_rest;
    EXPECT_LT(translation_distance(T_table_scan, T_table_scan_gt), 0.003f);
    EXPECT_LT(rotation_distance(T_table_scan, T_table_scan_gt), 0.035f);  // 2°
  }
  EXPECT_EQ(found, 1);
}

// The scan tracked by the pipeline through toy_car's first second: the still car touched on the
// roof by a hand, within 3 mm / 2° of the ground truth in every frame it is reported in, and
// reported (recognised or tracked) from the third frame on.
TEST(Scan, ScannedModelIsTrackedAgainstTheGroundTruth) {
  const Scanned& s = toy_car_scan();
  sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("toy_car"));
  sc.objects.resize(1);  // the still car; the carried copy and its pusher go
  sc.hands.resize(1);
  sc.frames = 30;
  const sim::Simulator sim(sc);
  ModelDatabase db;
  db.add(model_from_cloud("scanned_car", s.result.cloud));
  Perception perception(db, sim.depth_camera(), sim.T_table_camera());
  int reported = 0;
  for (int i = 0; i < sim.num_frames(); ++i) {
    const BopFrame f = sim.frame(i);
    const FrameResult r = perception.process(f.depth, f.timestamp_s);
    const Pose T_gt = sim.state_at(f.timestamp_s).T_table_object[0] * s.T_mesh_rest;
    bool here = false;
    for (const auto& o : r.objects) {
      if (o.status == TrackStatus::lost) continue;
      here = true;
      EXPECT_LT(translation_distance(o.T_table_object, T_gt), 0.003f) << "frame " << i;
      EXPECT_LT(rotation_distance(o.T_table_object, T_gt), 0.035f) << "frame " << i;
    }
    reported += here;
    if (i >= 2) {
      EXPECT_TRUE(here) << "frame " << i;
    }
  }
  EXPECT_GE(reported, sim.num_frames() - 2);
}

// The sim's rests (the additive change this scan needs): the car laid on its side (rest 9,
// tilt [90, 0]) stands on its lowest point, with its y axis pointing down, at the rest's x, y.
TEST(Scan, SimulatorRestsLayTheObjectOnItsSide) {
  // On the ideal plane (kinect_v2, named: on real_desk the rest is on the warped top, tilted by it;
  // tests/sim/table_rest_test.cpp checks that rest), where the seat is exact.
  const sim::Simulator sim(sim::load_scenario(sim::resolve_scenario("scan_toy_car"), {"camera.noise.preset=kinect_v2"}));
  const double t = 8 * 0.134 + 0.05;  // inside the ninth rest
  const Pose T = sim.state_at(t).T_table_object[0];
  float lowest = 1e9f;
  for (const auto& v : sim.object_models()[0].vertices) lowest = std::min(lowest, (T * v).z());
  EXPECT_NEAR(lowest, 0.0f, 1e-5f);  // float rounding of the seat
  EXPECT_NEAR((T.linear() * Eigen::Vector3f::UnitY()).z(), 1.0f, 1e-5f);  // roll +90° about x turns +y up
  EXPECT_NEAR(T.translation().x(), 0.30f, 1e-5f);
  EXPECT_EQ(sim.state_at(0.0).T_table_object[0].linear(), Eigen::Matrix3f::Identity());
}

// Bad input: frames of the empty table (no object), empty (all-invalid) frames, two objects,
// a depth image of the wrong size, too few views.
TEST(Scan, BadInputGivesAStatusOrAClearError) {
  sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("empty_table"));
  const sim::Simulator empty(sc);
  Scanner scanner(empty.depth_camera(), empty.T_table_camera());
  const ScanFrameResult none = scanner.add_frame(empty.frame(0).depth);
  EXPECT_EQ(none.status, ScanFrameStatus::no_object);
  EXPECT_FALSE(none.fused());
  EXPECT_NE(none.reason.find("no object"), std::string::npos) << none.reason;
  const DepthImage invalid(empty.depth_camera().width, empty.depth_camera().height, 0.0f);
  EXPECT_EQ(scanner.add_frame(invalid).status, ScanFrameStatus::no_object);
  DepthImage nan_frame(empty.depth_camera().width, empty.depth_camera().height, NAN);
  EXPECT_EQ(scanner.add_frame(nan_frame).status, ScanFrameStatus::no_object);
  EXPECT_THROW(scanner.add_frame(DepthImage(10, 10, 1.0f)), InputError);
  EXPECT_THROW(scanner.add_frame(DepthImage()), InputError);
  try {
    (void)scanner.finish();
    ADD_FAILURE() << "finish() with no view must throw";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("too few views"), std::string::npos) << e.what();
  }

  // Two tangibles on the table: the frame is skipped as several objects.
  const sim::Simulator two(sim::load_scenario(sim::resolve_scenario("cluttered_table")));
  Scanner s2(two.depth_camera(), two.T_table_camera());
  const ScanFrameResult several = s2.add_frame(two.frame(0).depth);
  EXPECT_EQ(several.status, ScanFrameStatus::several_objects) << several.reason;

  EXPECT_THROW(Scanner(CameraModel{}, Pose::Identity()), InputError);
  ScanConfig bad;
  bad.voxel = 0;
  EXPECT_THROW(Scanner(empty.depth_camera(), empty.T_table_camera(), bad), InputError);
}

}  // namespace
}  // namespace flowput::perception
