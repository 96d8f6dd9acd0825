// Recognition under occlusion through the whole pipeline (perception::Perception on simulated
// Kinect v2 frames): nothing of the ground truth handed in — the table fitted on the first frame
// (fit_table_plane, as `flowput serve` does), recognition from scratch over every frame.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "core/depth_cloud.hpp"
#include "io/mesh_io.hpp"
#include "perception/pipeline.hpp"
#include "perception/table_plane.hpp"
#include "sim/shapes.hpp"
#include "sim/simulator.hpp"
#include "table_truth.hpp"

namespace flowput::perception {
namespace {

constexpr float kDeg = std::numbers::pi_v<float> / 180;
// The shipped tangibles and their turns about z that map them onto themselves (0 = any).
const std::vector<std::pair<std::string, int>> kTangibles = {{"relief_map", 1},   {"toy_car", 1},           {"box_5x5x2", 4},
                                                             {"box_10x6x3", 2},   {"rounded_box_6x4x3", 2}, {"cylinder_4x6", 0},
                                                             {"blob_medium", 1}, {"box_3x3x2", 4}};

ModelDatabase tangible_database() {
  ModelDatabase db;
  for (const auto& [name, order] : kTangibles) db.add(ObjectModel(name, sim::make_shape(name)));
  return db;
}

int symmetry_of(const std::string& name) {
  for (const auto& [n, order] : kTangibles)
    if (n == name) return order;
  return 1;
}

// Rotation error modulo the model's symmetry about its z axis.
float rotation_error(const Pose& est, const Pose& truth, int order) {
  const Eigen::Matrix3f R = truth.linear().transpose() * est.linear();
  if (order == 0) return std::acos(std::clamp(R(2, 2), -1.0f, 1.0f));
  float best = 10;
  for (int k = 0; k < order; ++k) {
    const Eigen::Matrix3f S =
        Eigen::AngleAxisf(2 * std::numbers::pi_v<float> * static_cast<float>(k) / static_cast<float>(order), Eigen::Vector3f::UnitZ())
            .toRotationMatrix();
    best = std::min(best, Eigen::AngleAxisf(R * S.transpose()).angle());
  }
  return best;
}

// The pipeline on a scenario's frames with the table it fits itself on the first frame.
struct EndToEnd {
  const sim::Simulator& sim;
  const ModelDatabase& db;
  PipelineConfig cfg;
  std::optional<Perception> perception;
  Pose T_fit_sim = Pose::Identity();  // the simulator's table frame → the fitted one
  FrameResult step(int i) {
    const BopFrame f = sim.frame(i);
    if (i == 0) {
      const TablePlaneFit fit = fit_table_plane(depth_to_points(f.depth, f.camera));
      EXPECT_TRUE(fit.ok) << fit.reason;
      const Pose T_table_camera = fit.T_camera_table.inverse();
      T_fit_sim = T_table_camera * sim.T_table_camera().inverse();
      perception.emplace(db, sim.depth_camera(), T_table_camera, cfg);
    }
    return perception->process(f.depth, f.timestamp_s);
  }
  // Object k's true pose at frame i in the frame the pipeline reports in (its table pose, refined
  // from the fit), z above the true table top under it (table_truth.hpp): the frames' rotation and
  // x, y, not their offset along z (the drift and the sag the fitted plane took up).
  Pose truth(int i, size_t k) const {
    Pose T_pipeline_sim = *perception->T_table_camera() * sim.T_table_camera().inverse();
    T_pipeline_sim.translation().z() = 0;
    return T_pipeline_sim * testing::truth_above_table(sim, sim.state_at(i / sim.scenario().fps).T_table_object[k], sim.object_models()[k].bounds());
  }
};

struct Case {
  std::string shape;
  float x, y, yaw_deg;  // the occluder covers the rear half of the object's x axis: yaw turns it
  std::uint64_t seed;
};

sim::Scenario occluded_scene(const Case& c, float share, int frames) {
  const std::string yaml = "frames: " + std::to_string(frames) + "\nseed: " + std::to_string(c.seed) +
                           "\nobjects:\n  - {name: o, model: " + c.shape + ", pose: [" + std::to_string(c.x) + ", " + std::to_string(c.y) +
                           ", " + std::to_string(c.yaw_deg) + "]}\noccluders:\n  - {object: o, share: " + std::to_string(share) +
                           ", height_above: 0.03}\n";
  return sim::parse_scenario(yaml, "occluded_recognition_test");
}

// The first frame (of `frames`) in which the pipeline reports the right model within 3 mm per
// axis and 5° of the truth (the docs' tracking tolerance), −1 if none; `wrong` counts reports
// of anything else (another model, or elsewhere).
int frames_to_recognition(const Case& c, float share, int frames, const ModelDatabase& db, int& wrong, const PipelineConfig& cfg = {}) {
  const sim::Simulator sim(occluded_scene(c, share, frames));
  EndToEnd run{sim, db, cfg, std::nullopt};
  wrong = 0;
  for (int i = 0; i < frames; ++i) {
    const FrameResult r = run.step(i);
    const Pose truth = run.truth(i, 0);
    bool found = false;
    for (const auto& o : r.objects) {
      if (o.status == TrackStatus::lost) continue;
      const bool right = o.model_name == c.shape &&
                         (testing::estimate_above_table(o).translation() - truth.translation()).cwiseAbs().maxCoeff() <= 0.003f &&
                         rotation_error(o.T_table_object, truth, symmetry_of(c.shape)) <= 5 * kDeg;
      if (right)
        found = true;
      else
        ++wrong;
    }
    if (found) return i;
  }
  return -1;
}

// For a failure's message: what recognition says about each cluster of frame 0 on its own.
std::string reasons(const Case& c, float share, const ModelDatabase& db) {
  const sim::Simulator sim(occluded_scene(c, share, 1));
  const BopFrame f = sim.frame(0);
  const TablePlaneFit fit = fit_table_plane(depth_to_points(f.depth, f.camera));
  const Pose T_table_camera = fit.T_camera_table.inverse();
  const PreprocessResult pre = preprocess(f.depth, pixel_rays(f.camera), T_table_camera);
  const DepthView view{&f.depth, &f.camera, fit.T_camera_table};
  std::string out;
  for (const Cluster& k : pre.clusters) {
    if (k.touches_border) continue;
    const RecognitionResult r = recognize(k.points_table, db, {}, &view);
    out += "\n  cluster of " + std::to_string(k.points_table.size()) + " points" + (r.occluded ? " (occluded)" : "") + ": " +
           (r.found ? db.model(static_cast<size_t>(r.model)).name() + " coverage " + std::to_string(r.coverage) + " known " +
                          std::to_string(r.known_share) + " widths max " + std::to_string(r.extent_ratio_max)
                    : r.reason);
  }
  return out;
}

TEST(OccludedRecognition, HalfCoveredFromTheFirstFrameIsRecognisedWithin30Frames) {
  const ModelDatabase db = tangible_database();
  // Shapes, places, seeds and occluder directions (the cardboard covers the rear half of the
  // object's x axis, so the yaw turns it): every shipped tangible large enough that half of it
  // is still an object to the camera (the small boxes' halves are 2.5 and 1.5 cm wide).
  const std::vector<Case> cases = {{"relief_map", 0.05f, -0.02f, 0, 1},        {"relief_map", -0.12f, 0.08f, 135, 2},
                                   {"relief_map", 0.15f, 0.05f, 250, 3},       {"toy_car", -0.05f, -0.10f, 40, 4},
                                   {"toy_car", 0.20f, 0.10f, 200, 5},          {"box_10x6x3", 0.10f, -0.08f, 75, 6},
                                   {"rounded_box_6x4x3", -0.18f, 0.02f, 300, 7}};
  for (const Case& c : cases) {
    int wrong = 0;
    const int at = frames_to_recognition(c, 0.5f, 30, db, wrong);
    EXPECT_GE(at, 0) << c.shape << " at yaw " << c.yaw_deg << " seed " << c.seed << ": not recognised within 30 frames"
                     << (at < 0 ? reasons(c, 0.5f, db) : std::string());
    EXPECT_EQ(wrong, 0) << c.shape << " at yaw " << c.yaw_deg << " seed " << c.seed;
  }
}

TEST(OccludedRecognition, HalfCoveredFarFromTheCameraIsRecognisedWithin30Frames) {
  // Far from the camera's axis (the start of occlusion_path's 215 cm path, and places like it):
  // the camera sees the cluster's sides, and the visible half's principal axis is 6–24° off
  // the model's, so its widths along that axis (the half of the relief map: 18.8 × 13.9 cm)
  // exceed the whole model's (16.0 × 10.4 cm). Shapes, places, turns, shares and seeds vary.
  const ModelDatabase db = tangible_database();
  const std::vector<std::pair<Case, float>> cases = {{{"relief_map", -0.45f, 0.20f, 0.5f, 200}, 0.5f},
                                                     {{"relief_map", -0.45f, 0.20f, 0.5f, 201}, 0.6f},
                                                     {{"relief_map", 0.42f, -0.18f, 175, 202}, 0.5f},
                                                     {{"relief_map", -0.40f, -0.20f, 20, 203}, 0.4f},
                                                     {{"toy_car", -0.45f, 0.22f, 10, 204}, 0.5f},
                                                     {{"box_10x6x3", 0.45f, 0.20f, 200, 205}, 0.5f}};
  for (const auto& [c, share] : cases) {
    int wrong = 0;
    const int at = frames_to_recognition(c, share, 30, db, wrong);
    EXPECT_GE(at, 0) << c.shape << " at (" << c.x << ", " << c.y << ") yaw " << c.yaw_deg << " seed " << c.seed << " share " << share
                     << ": not recognised within 30 frames" << (at < 0 ? reasons(c, share, db) : std::string());
    EXPECT_EQ(wrong, 0) << c.shape << " at yaw " << c.yaw_deg << " seed " << c.seed;
  }
}

TEST(OccludedRecognition, AClusterTheFootprintGateTurnedAwayIsTriedAgainNextFrame) {
  // One frame's stray pixels (here 1 cm ledges at 2 cm height against both ends of the
  // object's x axis, across the middle half of its width, in frame 0 only) widen a cluster past
  // the footprint gate (by 2 cm; its tolerance is 1.5 cm) and leave its centre and nearly all of
  // its pixel count as they were, so that the next, clean frame's cluster is the one rejected
  // "at the same place and size". That rejection cost no candidate pose, so the cluster is tried
  // again at once rather than after PipelineConfig::retry_rejected_after_s (0.5 s = frame 15).
  const ModelDatabase db = tangible_database();
  const std::vector<Case> cases = {{"relief_map", 0.10f, -0.05f, 120, 12}, {"box_10x6x3", 0.05f, 0.12f, 30, 13}};
  for (const Case& c : cases) {
    const sim::Simulator sim(occluded_scene(c, 0.0f, 15));  // the cardboard covers nothing
    EndToEnd run{sim, db, {}, std::nullopt};
    const Aabb box = sim.object_models()[0].bounds();
    int at = -1;
    for (int i = 0; i < 15 && at < 0; ++i) {
      BopFrame f = sim.frame(i);
      if (i == 0) {  // the ledges: table frame z = 2 cm over x in [min − 1 cm, min] and [max, max + 1 cm] (object frame)
        const Pose T_object_camera = sim.state_at(0).T_table_object[0].inverse() * sim.T_table_camera();
        const std::vector<Eigen::Vector3f> rays = pixel_rays(f.camera);
        for (size_t p = 0; p < rays.size(); ++p) {
          const Eigen::Vector3f o = T_object_camera.translation(), d = T_object_camera.linear() * rays[p];
          const float t = (0.02f - o.z()) / d.z();  // along the ray (camera z = 1): the depth
          const Eigen::Vector3f q = o + t * d;
          const bool ledge = (q.x() > box.max.x() && q.x() < box.max.x() + 0.01f) || (q.x() < box.min.x() && q.x() > box.min.x() - 0.01f);
          if (t > 0 && ledge && std::abs(q.y() - box.center().y()) < 0.25f * box.size().y() &&
              (f.depth.data[p] <= 0 || t < f.depth.data[p]))
            f.depth.data[p] = t;
        }
      }
      if (i == 0) {
        const TablePlaneFit fit = fit_table_plane(depth_to_points(sim.frame(0).depth, f.camera));
        ASSERT_TRUE(fit.ok) << fit.reason;
        run.T_fit_sim = fit.T_camera_table.inverse() * sim.T_table_camera().inverse();
        run.perception.emplace(db, sim.depth_camera(), fit.T_camera_table.inverse());
      }
      const FrameResult r = run.perception->process(f.depth, f.timestamp_s);
      const Pose truth = run.truth(i, 0);
      for (const auto& o : r.objects) {
        const bool right = o.model_name == c.shape && (o.T_table_object.translation() - truth.translation()).cwiseAbs().maxCoeff() <= 0.003f &&
                           rotation_error(o.T_table_object, truth, symmetry_of(c.shape)) <= 5 * kDeg;
        EXPECT_TRUE(right) << c.shape << " seed " << c.seed << " frame " << i << ": '" << o.model_name << "' reported off its place";
        if (right && at < 0) at = i;
      }
      if (i == 0) {
        EXPECT_EQ(r.objects.size(), 0u) << c.shape << " seed " << c.seed << ": the ledge did not widen frame 0's cluster past the gate";
      }
    }
    // Frame 1, or a few frames later when a clean frame's own flying pixels fail the gate too;
    // never frame 15, when the rejection of frame 0 would have expired.
    EXPECT_TRUE(at >= 1 && at < 15) << c.shape << " seed " << c.seed << ": recognised at frame " << at;
  }
}

TEST(OccludedRecognition, WithoutOcclusionTolerantCoverageHalfCoveredIsNotRecognised) {
  // The same scene with RecognitionConfig::occlusion off: coverage counts the hidden half as
  // missing, and the relief map is never reported (what `flowput track` did on occlusion_path).
  const ModelDatabase db = tangible_database();
  PipelineConfig cfg;
  cfg.recognition.occlusion.enabled = false;
  int wrong = 0;
  EXPECT_EQ(frames_to_recognition({"relief_map", 0.05f, -0.02f, 0, 1}, 0.5f, 20, db, wrong, cfg), -1);
  EXPECT_EQ(wrong, 0);
}

TEST(OccludedRecognition, HalfCoveredUnknownObjectsAreNotTakenForTangibles) {
  // Placements in the style of the sweep: unknown boxes, a mug and a keyboard, each half under a
  // cardboard, beside unoccluded tangibles. Occlusion-tolerant coverage must not let a model be
  // accepted on part of an unknown object whose part in view contradicts it (wider than the
  // model, or the model would reach where the table is seen). Not here: an unknown object
  // whose part in view is a tangible's and whose rest is hidden (the half of a 7 × 4 × 3 cm box
  // is the rounded 6 × 4 × 3 one with 1 cm under the card): one depth image cannot tell them
  // apart (docs/PERCEPTION.md, "Recognition under occlusion", limits).
  const ModelDatabase db = tangible_database();
  struct Thing {
    std::string model;
    float x, y, yaw;
    bool tangible;
  };
  const std::vector<std::vector<Thing>> scenes = {
      {{"d_box_10x6x2", -0.15f, 0.05f, 20, false}, {"mug", 0.05f, 0.10f, 0, false}, {"box_5x5x2", 0.18f, -0.08f, 30, true},
       {"d_box_8x3x2", -0.02f, -0.10f, 110, false}},
      {{"d_box_4x4x2", 0.10f, 0.18f, 45, false}, {"keyboard", -0.05f, -0.22f, 5, false}, {"relief_map", 0.15f, 0.0f, 200, true},
       {"d_box_12x8x3", -0.20f, 0.14f, 300, false}},
      {{"d_box_12x4x2", 0.0f, 0.0f, 60, false}, {"d_box_3x2x1.5", 0.15f, 0.10f, 10, false}, {"toy_car", -0.18f, -0.10f, 80, true},
       {"d_box_10x6x2", 0.12f, -0.12f, 150, false}}};
  // Unknown boxes as meshes the scenario loads (written to a temporary folder).
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("occluded_recognition_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::map<std::string, Eigen::Vector3f> sizes = {{"d_box_10x6x2", {0.10f, 0.06f, 0.02f}}, {"d_box_8x3x2", {0.08f, 0.03f, 0.02f}},
                                                        {"d_box_4x4x2", {0.04f, 0.04f, 0.02f}},  {"d_box_12x8x3", {0.12f, 0.08f, 0.03f}},
                                                        {"d_box_12x4x2", {0.12f, 0.04f, 0.02f}},  {"d_box_3x2x1.5", {0.03f, 0.02f, 0.015f}}};
  for (const auto& [name, s] : sizes) save_ply((dir / (name + ".ply")).string(), sim::box(s.x(), s.y(), s.z()));
  for (size_t n = 0; n < scenes.size(); ++n) {
    std::string objects = "objects:\n", occluders = "occluders:\n";
    for (size_t k = 0; k < scenes[n].size(); ++k) {
      const Thing& t = scenes[n][k];
      const std::string model = sizes.count(t.model) ? (dir / (t.model + ".ply")).string() : t.model;
      objects += "  - {name: t" + std::to_string(k) + ", model: " + model + ", pose: [" + std::to_string(t.x) + ", " + std::to_string(t.y) +
                 ", " + std::to_string(t.yaw) + "]}\n";
      if (!t.tangible) occluders += "  - {object: t" + std::to_string(k) + ", share: 0.5, height_above: 0.03}\n";
    }
    const sim::Simulator sim(sim::parse_scenario("frames: 30\nseed: " + std::to_string(40 + n) + "\n" + objects + occluders, "placements"));
    EndToEnd run{sim, db, {}, std::nullopt};
    bool tangible_seen = false;
    for (int i = 0; i < 30; ++i) {
      const FrameResult r = run.step(i);
      for (const auto& o : r.objects) {
        if (o.status == TrackStatus::lost) continue;
        // Which placed thing is it? The nearest by top-view centre.
        size_t nearest = 0;
        float best = 1e9f;
        for (size_t k = 0; k < scenes[n].size(); ++k) {
          const float d = (run.truth(i, k).translation() - o.T_table_object.translation()).head<2>().norm();
          if (d < best) best = d, nearest = k;
        }
        const Thing& t = scenes[n][nearest];
        EXPECT_TRUE(t.tangible && t.model == o.model_name && best < 0.01f)
            << "scene " << n << " frame " << i << ": '" << o.model_name << "' reported " << best * 100 << " cm from the " << t.model;
        tangible_seen = tangible_seen || (t.tangible && t.model == o.model_name);
      }
    }
    // The unoccluded tangible is recognised (the scene is not simply blind).
    EXPECT_TRUE(tangible_seen) << "scene " << n;
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace flowput::perception
