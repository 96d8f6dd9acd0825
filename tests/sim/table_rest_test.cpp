// Objects resting on a warped table (sim/table_rest.hpp) and the simulator placing tangibles,
// clutter and carried objects on the real_desk preset's warped table top: the ground truth is
// where the rendered object is, and its bottom is on the rendered table top.
#include "sim/table_rest.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/depth_cloud.hpp"
#include "sim/ray_cast.hpp"
#include "sim/shapes.hpp"
#include "sim/simulator.hpp"

namespace flowput::sim {
namespace {

// The lowest and highest gap (metres) between a mesh at T_table_object and the table top under
// its vertices, over the vertices within `band` of its lowest one in the table frame.
std::pair<float, float> bottom_gap(const TriangleMesh& mesh, const Pose& T_table_object, const TableHeight& height, float band = 1e-3f) {
  float lowest = std::numeric_limits<float>::infinity();
  for (const auto& v : mesh.vertices) lowest = std::min(lowest, (T_table_object * v).z());
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  for (const auto& v : mesh.vertices) {
    const Eigen::Vector3f p = T_table_object * v;
    if (p.z() > lowest + band + 0.01f) continue;  // the bottom (and a centimetre above it: a tilt)
    const float gap = p.z() - height(p.x(), p.y());
    lo = std::min(lo, gap);
    if (p.z() <= lowest + band) hi = std::max(hi, gap);
  }
  return {lo, hi};
}

TEST(TableRest, OnATiltedPlaneTheWholeFootprintLiesOnItAndTheObjectTakesItsNormal) {
  const TriangleMesh box_mesh = box(0.10f, 0.06f, 0.03f);
  const std::vector<Eigen::Vector3f> feet = footprint(box_mesh, Eigen::Matrix3f::Identity());
  ASSERT_GE(feet.size(), 4u);
  for (const float slope_x : {-0.02f, 0.0f, 0.015f})
    for (const float yaw : {0.0f, 0.7f, 2.5f}) {
      const float slope_y = 0.01f - slope_x / 2;
      const TableHeight plane = [&](float x, float y) { return -0.002f + slope_x * x + slope_y * y; };
      const Pose T_base = planar_pose(0.2f, -0.1f, 0, yaw);
      const Pose T = rest_on_table(feet, T_base, plane) * T_base;
      // A plane is the one surface the fit is exact on: every footprint point on it (float
      // rounding of poses 0.2 m from the origin: micrometres).
      for (const auto& f : feet) {
        const Eigen::Vector3f p = T * f;
        EXPECT_NEAR(p.z(), plane(p.x(), p.y()), 5e-6f) << slope_x << " " << yaw;
      }
      const Eigen::Vector3f normal = Eigen::Vector3f(-slope_x, -slope_y, 1).normalized();
      EXPECT_LT((T.linear() * Eigen::Vector3f::UnitZ()).cross(normal).norm(), 1e-4f);  // radians
      // Its yaw and place on the table are kept: the footprint's centre moves by the tilt alone.
      EXPECT_LT((T.translation() - T_base.translation()).head<2>().norm(), 1e-3f);
    }
}

TEST(TableRest, OnASagAndABoardStepItTouchesAndEntersNowhere) {
  const TriangleMesh meshes[] = {box(0.08f, 0.08f, 0.04f),
                                 box(0.20f, 0.05f, 0.02f)};
  // A bowl of 6 mm over a 1 m table plus a 1.5 mm board step at x = 0.05.
  const TableHeight top = [](float x, float y) {
    return -0.006f * (1 - 4 * x * x) * (1 - 4 * y * y) + (x > 0.05f ? 0.0015f : 0.0f);
  };
  for (const auto& mesh : meshes) {
    const std::vector<Eigen::Vector3f> feet = footprint(mesh, Eigen::Matrix3f::Identity());
    for (const float x : {-0.3f, 0.0f, 0.05f, 0.12f})
      for (const float yaw : {0.0f, 0.4f, 1.3f}) {
        const Pose T_base = planar_pose(x, 0.1f, 0, yaw);
        const Pose T = rest_on_table(feet, T_base, top) * T_base;
        const auto [lo, hi] = bottom_gap(mesh, T, top);
        // Touches: some footprint point is on the top; enters nowhere (within float rounding).
        EXPECT_GT(lo, -1e-6f) << "x " << x << " yaw " << yaw;
        EXPECT_LT(std::min(lo, hi), 1e-6f) << "x " << x << " yaw " << yaw;
        // Without the rest the object would float by the sag (≥ 2 mm under the whole footprint here).
        EXPECT_GT(bottom_gap(mesh, T_base, top).first, 0.0015f) << "x " << x;
      }
  }
}

// real_desk with a strong warp (8 mm sag, 2 mm board steps) and only its warp: no random noise,
// bias, drift, multipath or material offsets, so the rendered depth is the geometry.
Scenario warped_desk(std::uint64_t seed) {
  Scenario s = parse_scenario(
      "frames: 40\nfps: 10\n"
      "table: {size: [1.2, 0.8]}\n"
      "camera: {noise: {preset: real_desk, desk: {warp_sag_m: 0.008, warp_board_width_m: 0.25, warp_board_step_m: 0.002}}}\n"
      "objects:\n"
      "  - {name: still, model: box_10x6x3, pose: [0.02, 0.03, 25]}\n"
      "  - {name: map, model: relief_map, pose: [-0.20, -0.08, -10]}\n"
      "  - {name: slides, model: box_5x5x2, path: {waypoints: [[-0.25, 0.12], [0.25, 0.10]], speed: 0.1}}\n"
      "  - {name: lifted, model: box_5x5x2, path: {waypoints: [[0.2, -0.15, 0], [0.2, -0.15, 0.05], [0.1, -0.1, 0.05], [0.1, -0.1, 0]], speed: 0.1}}\n"
      "  - {name: turned, model: toy_car, rests: [{pose: [0.25, 0.05, 30], tilt_deg: [90, 0], duration: 1}, {pose: [0.22, 0.05, 0], tilt_deg: [0, 0], duration: 1}]}\n"
      "clutter:\n"
      "  - {model: mug, pose: [-0.05, 0.18, 0]}\n"
      "hands:\n"
      "  - {touches: [{target: table, top: [0.30, -0.20], start: 3.0, dwell: 0.5}]}\n",
      "warped.yaml");
  s.seed = seed;
  DepthNoiseConfig& n = s.camera.noise;
  n.sigma_base_m = n.sigma_per_m = n.sigma_quadratic_per_m = 0;
  n.flying_probability = 0;
  n.random_dropout_rate = 0;
  n.depth_step_m = 0;
  n.desk.bias_radial_m = n.desk.bias_lowfreq_m = 0;
  n.desk.drift_warmup_m = n.desk.drift_tilt_deg_per_hour = 0;
  n.desk.multipath_m = n.desk.material_offset_m = 0;
  return s;
}

TEST(SimulatorOnAWarpedTable, ObjectsRestOnTheRenderedTableTopAndTheGroundTruthIsWhereTheyAreRendered) {
  for (const std::uint64_t seed : {1u, 5u, 12u}) {
    const Simulator sim(warped_desk(seed));
    const TableHeight top = [&sim](float x, float y) { return sim.table_top_height(x, y); };
    const auto rays = pixel_rays(sim.depth_camera());
    const Pose& T_table_camera = sim.T_table_camera();
    const Pose T_camera_table = T_table_camera.inverse();
    for (const int index : {0, 8, 15, 25, 39}) {
      const BopFrame f = sim.frame(index);
      const SceneState st = sim.state_at(f.timestamp_s);
      for (size_t k = 0; k < sim.object_models().size(); ++k) {
        const TriangleMesh& mesh = sim.object_models()[k];
        const Pose& T = st.T_table_object[k];
        // The ground truth the frame reports is the state's pose.
        EXPECT_LT((f.gt[k].T_camera_object.matrix() - (T_camera_table * T).matrix()).norm(), 1e-5f);
        // The mesh at that pose stands on the table top: its bottom touches it (a tenth of a
        // millimetre: the footprint is the renderer's vertices, 1 cm apart, and the warp's
        // curvature between them is hundredths of a millimetre) and nowhere enters it. Lifted
        // objects are above it.
        const auto [lo, hi] = bottom_gap(mesh, T, top);
        EXPECT_GT(lo, -1e-4f) << "seed " << seed << " frame " << index << " " << mesh.name;
        const bool on_table = !(mesh.name == "lifted" && index >= 4 && index <= 23);
        if (on_table) EXPECT_LT(std::min(lo, hi), 1e-4f) << "seed " << seed << " frame " << index << " " << mesh.name;
        else EXPECT_GT(lo, 0.01f) << "seed " << seed << " frame " << index;
      }
      // The render agrees: every object pixel's depth is the mesh's at its ground-truth pose (ray
      // cast; 0.05 mm: the renderer's subdivided mesh against the original, float depth), and every
      // table pixel is on the warped top (0.05 mm).
      int object_px = 0, table_px = 0, missed = 0;
      for (size_t i = 0; i < rays.size(); i += 7) {
        const std::uint16_t id = f.instances.data[i];
        const float z = f.depth.data[i];
        if (!(z > 0)) continue;
        const Eigen::Vector3f p_table = T_table_camera * (rays[i] * z);
        if (id == kInstanceTable) {
          // Beside a board step (within the 6 mm a ray at the image's edge moves over 8 mm of
          // sag) the ray may meet either board.
          if (std::abs(top(p_table.x() - 0.006f, p_table.y()) - top(p_table.x() + 0.006f, p_table.y())) > 5e-5f) continue;
          EXPECT_NEAR(p_table.z(), top(p_table.x(), p_table.y()), 5e-5f) << "pixel " << i << " at " << p_table.transpose() << " seed " << seed << " frame " << index;
          ++table_px;
        } else if (id >= kInstanceObject && id < kInstanceClutter) {
          const size_t k = id - kInstanceObject;
          const Pose T_object_camera = st.T_table_object[k].inverse() * T_table_camera;
          const auto hit = ray_cast(sim.object_models()[k], T_object_camera.translation(), T_object_camera.linear() * rays[i].normalized());
          if (!hit) {  // a silhouette pixel the rasteriser gave the object and the exact ray misses
            ++missed;
            continue;
          }
          const float depth_gt = (T_object_camera.inverse() * hit->point).z();
          EXPECT_NEAR(z, depth_gt, 5e-5f) << "pixel " << i << " of object " << k;
          ++object_px;
        }
      }
      EXPECT_GT(object_px, 100);
      EXPECT_LT(missed, object_px / 50 + 1);
      EXPECT_GT(table_px, 1000);
    }
  }
}

TEST(SimulatorOnAWarpedTable, ClutterAndTableTouchesAreOnTheWarpedTopAndAnIdealTableIsUnchanged) {
  const Simulator sim(warped_desk(3));
  const TableHeight top = [&sim](float x, float y) { return sim.table_top_height(x, y); };
  // The mug (clutter) stands on the top, and the rendered mug is at that pose: every mug pixel's
  // depth is the mesh's there (0.05 mm, as for the objects).
  ASSERT_EQ(sim.T_table_clutter().size(), 1u);
  const TriangleMesh mug_mesh = make_shape("mug");
  const Pose& T_mug = sim.T_table_clutter()[0];
  const auto [lo, hi] = bottom_gap(mug_mesh, T_mug, top);
  EXPECT_GT(lo, -1e-4f);
  EXPECT_LT(std::min(lo, hi), 1e-4f);
  const BopFrame f = sim.frame(0);
  const auto rays = pixel_rays(sim.depth_camera());
  const Pose T_mug_camera = T_mug.inverse() * sim.T_table_camera();
  int mug_px = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    if (f.instances.data[i] != kInstanceClutter || !(f.depth.data[i] > 0)) continue;
    const auto hit = ray_cast(mug_mesh, T_mug_camera.translation(), T_mug_camera.linear() * rays[i].normalized());
    if (!hit) continue;
    EXPECT_NEAR(f.depth.data[i], (T_mug_camera.inverse() * hit->point).z(), 5e-5f) << "pixel " << i;
    ++mug_px;
  }
  EXPECT_GT(mug_px, 100);
  // A touch on the table: the contact point is on the warped top (not on z = 0: 1 mm or more here).
  int table_contacts = 0;
  for (const TouchContactGt& c : sim.state_at(3.2).contacts)
    if (c.surface == "table" && c.touching) {
      EXPECT_NEAR(c.point_table.z(), top(c.point_table.x(), c.point_table.y()), 1e-5f);
      EXPECT_GT(std::abs(c.point_table.z()), 1e-3f);
      ++table_contacts;
    }
  EXPECT_EQ(table_contacts, 1);
  // An ideal table: every pose exactly as the scenario says (the plane z = 0 is the table).
  Scenario ideal = warped_desk(3);
  ideal.camera.noise.desk.enabled = false;
  const Simulator flat(ideal);
  const SceneState st = flat.state_at(0.0);
  EXPECT_TRUE(st.T_table_object[0].isApprox(planar_pose(0.02f, 0.03f, 0, 25 * 3.14159265f / 180), 1e-6f));
  // With the warp the same object is moved along z (by the table under it) and barely in x, y.
  const SceneState warped = sim.state_at(0.0);
  EXPECT_GT(std::abs(warped.T_table_object[0].translation().z()), 1e-3f);
  EXPECT_LT((warped.T_table_object[0].translation() - st.T_table_object[0].translation()).head<2>().norm(), 1e-3f);
}

}  // namespace
}  // namespace flowput::sim
