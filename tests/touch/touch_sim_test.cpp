// Touch detection on simulated frames, against the simulator's contact ground truth.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <vector>

#include "core/depth_cloud.hpp"
#include "perception/preprocess.hpp"
#include "sim/scenario.hpp"
#include "sim/shapes.hpp"
#include "sim/simulator.hpp"
#include "touch/touch_contacts.hpp"
#include "touch/touch_regions.hpp"
#include "touch/touch_tracker.hpp"
#include "sim_runner.hpp"

namespace flowput::touch {
namespace {

TEST(TouchSim, FindsTouchesOnEverySurfaceTypeAtTheRightPlace) {
  // touch_targets: a side facing the user, a side facing +x, the relief map's peak (convex) and
  // valley (concave), the table. For each, the frames from just before contact to mid-dwell.
  const sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("touch_targets"));
  SimRunner runner(sc);
  const char* names[] = {"side (frontal)", "side (lateral)", "convex", "concave", "table"};
  std::vector<float> errors;
  for (int t = 0; t < 5; ++t) {
    const sim::TouchSpec& spec = sc.hands[0].touches[static_cast<size_t>(t)];
    const int contact = runner.frame_of(spec.start);
    const SegmentRun run = runner.segment(contact - 4, contact + 8);
    int downs = 0, elsewhere = 0;
    const TouchContactGt& target = *touching(run.frames.back());
    for (const TouchEvent& e : run.events) {
      if (e.phase != TouchPhase::down) continue;
      if ((e.position_table - target.point_table).norm() > 0.03f) {
        // The curled fingers under the palm come within ~8-11 mm of the table when the index
        // finger touches a low side; they are behind its object contact and dropped (step 8).
        ++elsewhere;
        continue;
      }
      ++downs;
      // The ground truth at the frame of the down, or the first frame in contact.
      const BopFrame* f = nullptr;
      for (const auto& fr : run.frames)
        if (fr.timestamp_s >= e.time_s - 1e-6 && touching(fr)) {
          f = &fr;
          break;
        }
      ASSERT_NE(f, nullptr) << names[t];
      const TouchContactGt& gt = *touching(*f);
      EXPECT_EQ(to_string(e.contact.surface), gt.surface) << names[t];
      if (gt.surface == "object") {
        EXPECT_EQ(e.contact.model_name, sc.objects[static_cast<size_t>(gt.instance_id - sim::kInstanceObject)].name) << names[t];
      }
      // The touch-position claim (Table 4's target, docs/TOUCH.md): per axis a mean error within
      // 3 mm and σ within 2 mm. Each touch within mean + 2σ = 7 mm on every axis; the mean over the
      // five surfaces is asserted below. On the block's sides the table-frame error includes the
      // tracked pose's own error.
      const Eigen::Vector3f err = e.position_table - gt.point_table;
      errors.push_back(err.cwiseAbs().maxCoeff());
      EXPECT_LT(err.cwiseAbs().maxCoeff(), 0.007f) << names[t] << ": reported " << e.position_table.transpose() << ", true "
                                                   << gt.point_table.transpose();
      // The normal of the touched surface: up for tops and the table, horizontal on the sides.
      EXPECT_GT(e.contact.normal_table.dot(gt.normal_table), 0.8f) << names[t];
    }
    EXPECT_EQ(downs, 1) << names[t] << ": exactly one touch goes down on the target";
    EXPECT_EQ(elsewhere, 0) << names[t] << ": touches elsewhere (curled fingers)";
  }
  // The mean of the five worst-axis errors: the 3 mm claim plus 1 mm, the standard error of a
  // mean of five samples of σ 2 mm (2 / √5 ≈ 0.9 mm).
  ASSERT_EQ(errors.size(), 5u);
  float mean = 0;
  for (float e : errors) mean += e / static_cast<float>(errors.size());
  std::printf("touch position error: mean %.2f mm over %zu surfaces\n", static_cast<double>(mean * 1e3f), errors.size());
  EXPECT_LT(mean, 0.004f);
}

TEST(TouchSim, ATouchedBlockStaysWhereItIs) {
  // A finger on the block's side is in the tracker's crop (the hand and the block are one body
  // cluster); it used to pull the tracked pose ≈ 5 mm towards the hand. The pipeline now leaves
  // body points off the model's surface out of ICP: the block must stay put while touched.
  const sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("touch_targets"));
  SimRunner runner(sc);
  for (int t = 0; t < 2; ++t) {
    const sim::TouchSpec& spec = sc.hands[0].touches[static_cast<size_t>(t)];
    const int contact = runner.frame_of(spec.start);
    const SegmentRun run = runner.segment(contact - 10, contact + runner.frame_of(spec.dwell));
    int in_contact = 0;
    float worst = 0, sum = 0;
    for (size_t i = 0; i < run.frames.size(); ++i) {
      if (!touching(run.frames[i])) continue;
      const Pose truth = runner.sim().state_at(run.frames[i].timestamp_s).T_table_object[0];
      for (const auto& o : run.objects[i])
        if (o.model_name == "block" && o.status != perception::TrackStatus::lost) {
          ++in_contact;
          worst = std::max(worst, (o.T_table_object.translation() - truth.translation()).norm());
          sum += (o.T_table_object.translation() - truth.translation()).norm();
        }
    }
    EXPECT_GT(in_contact, 10) << "touch " << t << ": the block is tracked while touched";
    // The pull used to be 5-7 mm at worst (5.9 and 6.5 mm here) and ≈ 5.5 mm on average. What is
    // left is the tracker's own error on this block with a hand in view: 2-3 mm, jumping by ±2 mm
    // between frames already before the finger arrives (perception, not the hand's pull). So
    // 4.5 mm at worst and 3.5 mm on average.
    EXPECT_LT(worst, 0.0045f) << "touch " << t << ": the block moved with the hand by " << worst * 1e3 << " mm";
    EXPECT_LT(sum / static_cast<float>(std::max(in_contact, 1)), 0.0035f) << "touch " << t;
  }
}

TEST(TouchSim, HoveringFingersAreNotTouches) {
  // A finger hovering 10 mm and 15 mm above the table and 10 mm above the block's top, each for
  // half a second: the issue's target is no false touch from 10 mm up.
  const std::string yaml = R"(
frames: 200
objects:
  - {name: block, model: box_10x6x3, pose: [0.12, 0.0, 0]}
hands:
  - name: right
    offset: 0.06
    touches:
      - {target: table, top: [-0.05, -0.15], start: 0.9, dwell: 0.5, gap: 0.010}
      - {target: table, top: [0.0, -0.2], start: 2.4, dwell: 0.5, gap: 0.015}
      - {target: block, top: [0.0, 0.0], start: 3.9, dwell: 0.5, gap: 0.010}
)";
  const sim::Scenario sc = sim::parse_scenario(yaml, "hover.yaml");
  SimRunner runner(sc);
  for (const auto& spec : sc.hands[0].touches) {
    const int contact = runner.frame_of(spec.start);
    const SegmentRun run = runner.segment(contact - 6, contact + runner.frame_of(spec.dwell) + 2);
    int hover_frames = 0;
    for (const auto& f : run.frames)
      for (const auto& c : f.contacts) hover_frames += !c.touching && c.distance >= spec.gap - 1e-4f;
    EXPECT_GT(hover_frames, 10) << "the hand hovers in these frames";
    for (const auto& e : run.events) ADD_FAILURE() << "false touch " << to_string(e.phase) << " hovering at " << spec.gap * 1e3 << " mm";
  }
}

TEST(TouchSim, AFingertipOnTheConvexPeakKeepsItsRimAndGoesDownWithinTwoFrames) {
  // Seen from above, a fingertip's front and lower rim is a 1-2 pixel band over a steep depth
  // step that the isolated-point filter drops (too few neighbours within 7.5 mm); without it the
  // lowest visible points are the top of the finger, 16-18 mm up in one frame out of three, and
  // a touch on the relief's peak went down 3 frames late or not at all (touch_bench). Perception
  // gives those pixels back to the body (perception/body_edges.hpp). Ground truth: the
  // simulator's hand pixels on the true fingertip (their point within 14 mm of its centre).
  const std::string yaml = R"(
frames: 1
seed: 4
objects:
  - {name: block, model: box_10x6x3, pose: [0.12, 0.0, 0]}
  - {name: relief, model: relief_map, pose: [-0.12, 0.02, 0]}
hands:
  - name: right
    offset: 0.06
    touches:
      - {target: relief, top: [-0.035, 0.012], start: 1.0, dwell: 0.4, approach: [-0.2, 0.62, -0.76]}
      - {target: relief, top: [-0.034, 0.013], start: 2.3, dwell: 0.4, approach: [0.2, 0.62, -0.76]}
)";
  sim::Scenario sc = sim::parse_scenario(yaml, "convex.yaml");
  sc.frames = 100;
  SimRunner runner(sc, {}, true);
  const std::vector<Eigen::Vector3f> rays = pixel_rays(runner.sim().depth_camera());
  int on_tip = 0, in_body = 0, in_preprocess_body = 0;
  for (const auto& spec : sc.hands[0].touches) {
    const int contact = runner.frame_of(spec.start);
    const SegmentRun run = runner.segment(contact - 3, contact + 6);
    int first_touching = -1, downs = 0, down_frame = -1;
    for (size_t k = 0; k < run.frames.size(); ++k) {
      const BopFrame& f = run.frames[k];
      if (first_touching < 0 && touching(f)) first_touching = static_cast<int>(k);
      const sim::SceneState st = runner.sim().state_at(f.timestamp_s);
      if (!touching(f) || !st.hands[0]) continue;
      // Which pixels preprocess alone puts in a body, and which the pipeline hands on.
      const perception::PreprocessResult pre = perception::preprocess(f.depth, rays, runner.sim().T_table_camera());
      std::vector<std::uint8_t> body(f.depth.size(), 0);
      for (const auto& c : pre.clusters)
        if (c.touches_border)
          for (int p : c.pixels) body[static_cast<size_t>(p)] |= 1;
      for (const auto& b : run.bodies[k])
        for (int p : b.pixels) body[static_cast<size_t>(p)] |= 2;
      for (size_t i = 0; i < f.depth.size(); ++i) {
        if (!f.hand_mask.data[i] || !(f.depth.data[i] > 0)) continue;
        const Eigen::Vector3f p = runner.sim().T_table_camera() * (rays[i] * f.depth.data[i]);
        if ((p - st.hands[0]->fingertip).norm() > 0.014f) continue;
        ++on_tip;
        in_preprocess_body += (body[i] & 1) != 0;
        in_body += (body[i] & 2) != 0;
        EXPECT_TRUE(!(body[i] & 1) || (body[i] & 2)) << "the pipeline's body keeps every pixel of preprocess's";
      }
    }
    for (const TouchEvent& e : run.events) {
      if (e.phase != TouchPhase::down) continue;
      ++downs;
      for (size_t k = 0; k < run.frames.size(); ++k)
        if (std::abs(run.frames[k].timestamp_s - e.time_s) < 1e-6) down_frame = static_cast<int>(k);
    }
    ASSERT_GE(first_touching, 0);
    EXPECT_EQ(downs, 1) << "one touch on the peak at " << spec.start << " s";
    // The issue's latency: contact → down within 2 frames (a down may come a frame before the
    // simulator's contact: the threshold lies above the surface).
    EXPECT_LE(down_frame - first_touching, 2) << "touch at " << spec.start << " s";
  }
  ASSERT_GT(on_tip, 60);
  // Measured (three touches): preprocess alone keeps 88 % of the fingertip's pixels in the body,
  // the pipeline's bodies 92 % — the missing 4-5 % are the rim, the lowest points (the rest:
  // flying pixels mixed into the background, with one body neighbour or none).
  EXPECT_GT(in_body, in_preprocess_body + on_tip / 40) << in_body << " vs " << in_preprocess_body << " of " << on_tip;
  EXPECT_GT(in_body, on_tip * 85 / 100) << in_body << " of " << on_tip;
}

TEST(TouchSim, AFingertipInTheValleyIsFittedAndTouchesWhereItRests) {
  // The relief's river valley is about as wide as the fingertip: its walls hide the finger's
  // lower half, and the tip's centroid moved back r/2 along the view put the fingertip's centre
  // 3-4 mm too high (touch_bench diag 3). The capsule end fitted to the hand's points
  // (ContactConfig::capsule_fit) finds it within 2.5 mm over a touch. Three touches from different directions
  // (the arm's side, ±20° around it), each frame in contact compared with the simulator's
  // fingertip centre and contact point; the same bodies with the fit switched off as reference.
  const std::string yaml = R"(
frames: 1
seed: 4
objects:
  - {name: block, model: box_10x6x3, pose: [0.12, 0.0, 0]}
  - {name: relief, model: relief_map, pose: [-0.12, 0.02, 0]}
hands:
  - name: right
    offset: 0.06
    touches:
      - {target: relief, top: [0.0, -0.012], start: 1.0, dwell: 0.4}
      - {target: relief, top: [0.001, -0.011], start: 2.3, dwell: 0.4, approach: [-0.2, 0.62, -0.76]}
      - {target: relief, top: [-0.001, -0.013], start: 3.6, dwell: 0.4, approach: [0.2, 0.62, -0.76]}
)";
  sim::Scenario sc = sim::parse_scenario(yaml, "concave.yaml");
  sc.frames = 130;
  SimRunner runner(sc, {}, true);
  ContactConfig old_cfg = runner.contact_config();
  old_cfg.capsule_fit = false;
  double frame_err = 0, old_frame_err = 0;  // mean over frames of |centre − true centre|
  int frames = 0;
  for (const auto& spec : sc.hands[0].touches) {
    const int contact = runner.frame_of(spec.start);
    const SegmentRun run = runner.segment(contact + 1, contact + 10);
    int downs = 0;
    for (const TouchEvent& e : run.events) downs += e.phase == TouchPhase::down;
    EXPECT_EQ(downs, 1) << "touch at " << spec.start << " s";
    Eigen::Vector3f centre_err = Eigen::Vector3f::Zero(), point_err = Eigen::Vector3f::Zero();
    int n = 0;
    for (size_t k = 0; k < run.frames.size(); ++k) {
      const TouchContactGt* gt = touching(run.frames[k]);
      const sim::SceneState st = runner.sim().state_at(run.frames[k].timestamp_s);
      if (!gt || !st.hands[0]) continue;
      const ContactResult old_c = find_contacts(run.bodies[k], run.objects[k], runner.db(), runner.camera(), old_cfg);
      for (const TouchContact& c : run.contacts[k]) {
        if (c.surface != SurfaceKind::object || c.model_name != "relief") continue;
        const Eigen::Vector3f ec = c.fingertip_table - st.hands[0]->fingertip;
        centre_err += ec;
        point_err += c.point_table - gt->point_table;
        frame_err += ec.norm();
        ++n;
        ++frames;
        for (const TouchContact& o : old_c.contacts)
          if (o.surface == SurfaceKind::object && o.model_name == "relief") old_frame_err += (o.fingertip_table - st.hands[0]->fingertip).norm();
        if (std::getenv("TOUCH_TEST_DEBUG"))
          std::fprintf(stderr, "touch %.1f frame %zu: centre err %+.1f %+.1f %+.1f mm\n", spec.start, k, ec.x() * 1e3, ec.y() * 1e3, ec.z() * 1e3);
      }
    }
    ASSERT_GT(n, 6) << "touch at " << spec.start << " s";
    centre_err /= static_cast<float>(n);
    point_err /= static_cast<float>(n);
    // Per frame the fitted centre wobbles by 2-4 mm along the finger (the cap's front faces
    // down and away: its forward-most visible pixels come and go); over a touch's frames — what
    // Table 4 scores — it is within 2.5 mm (measured: 2.4, 0.8, 0.7 mm).
    EXPECT_LT(centre_err.norm(), 0.003f) << "touch at " << spec.start << " s: " << centre_err.transpose();
    // The touch point, averaged likewise: within 4.5 mm on every axis (the bench's worst of 15
    // concave touches: 4.1 mm; Table 4's 3 mm target is on the mean over 15 touches).
    EXPECT_LT(point_err.cwiseAbs().maxCoeff(), 0.0045f) << "touch at " << spec.start << " s: " << point_err.transpose();
  }
  // Per frame, against the old estimate on the same bodies (measured: 3.3 against 4.0 mm).
  EXPECT_LT(frame_err, old_frame_err) << frame_err / frames << " vs " << old_frame_err / frames;
}

TEST(TouchSim, AHandAwayFromTheObjectsTouchesOnlyTheTable) {
  const sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("touch_targets"));
  SimRunner runner(sc);
  const int contact = runner.frame_of(sc.hands[0].touches[4].start);  // the table, 18 cm from the objects
  const SegmentRun run = runner.segment(contact - 10, contact + 10);
  int table = 0;
  for (const auto& frame_contacts : run.contacts)
    for (const auto& c : frame_contacts) {
      EXPECT_EQ(c.surface, SurfaceKind::table);
      table += c.surface == SurfaceKind::table;
    }
  EXPECT_GT(table, 5);
  for (const auto& e : run.events) EXPECT_EQ(e.contact.surface, SurfaceKind::table);
}

TEST(TouchSim, RegionsFireWithTheirNames) {
  // The toy car with its shipped region file: a touch on the roof and one on the bonnet.
  const std::string yaml = R"(
frames: 120
objects:
  - {name: toy_car, model: toy_car, pose: [0.0, 0.0, 0]}
hands:
  - name: right
    offset: 0.06
    touches:
      - {target: toy_car, top: [-0.011, 0.0], start: 0.9, dwell: 0.5}
      - {target: toy_car, top: [0.055, 0.0], start: 2.4, dwell: 0.5}
)";
  std::ifstream in(std::string(FLOWPUT_SOURCE_DIR) + "/scenarios/regions/toy_car.regions.json");
  ASSERT_TRUE(in) << "scenarios/regions/toy_car.regions.json";
  std::stringstream ss;
  ss << in.rdbuf();
  const RegionSet regions = parse_regions(ss.str(), "toy_car.regions.json");
  const sim::Scenario sc = sim::parse_scenario(yaml, "car.yaml");
  SimRunner runner(sc);
  const char* expected[] = {"roof", "bonnet"};
  for (int t = 0; t < 2; ++t) {
    const int contact = runner.frame_of(sc.hands[0].touches[static_cast<size_t>(t)].start);
    const SegmentRun run = runner.segment(contact - 3, contact + 6);
    // The ground truth's contact point lies in the region (the file agrees with the shape)…
    EXPECT_EQ(regions.region_at(touching(run.frames.back())->point_object), expected[t]);
    // …and so does the detected touch.
    int downs = 0;
    for (const auto& e : run.events) {
      if (e.phase != TouchPhase::down) continue;
      ++downs;
      EXPECT_EQ(regions.region_at(e.contact.point_object, e.contact.sample, e.contact.triangle), expected[t]);
    }
    EXPECT_EQ(downs, 1) << expected[t];
  }
}

TEST(TouchSim, ATouchOnAHeldObjectCounts) {
  // §9.3: one hand holds the box 7 cm above the table (tilted 8°, moving), the other touches its
  // north side (scenarios/held_box.yaml). The box is tracked in 6 DoF while held (perception's held mode),
  // so the touch lands on it, in its own frame, like a touch on a resting object.
  const sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("held_box"));
  SimRunner runner(sc);
  const sim::TouchSpec& spec = sc.hands[1].touches[0];
  const SegmentRun run = runner.segment(1, runner.frame_of(spec.start + spec.dwell + 0.3));
  auto toucher_contact = [](const BopFrame& f) -> const TouchContactGt* {
    for (const auto& c : f.contacts)
      if (c.touching && c.hand == 1) return &c;
    return nullptr;
  };
  int downs_on_it = 0;
  for (const TouchEvent& e : run.events) {
    if (e.phase != TouchPhase::down) continue;
    // The frame of the down, or the first in contact after it.
    const TouchContactGt* gt = nullptr;
    for (const auto& fr : run.frames)
      if (fr.timestamp_s >= e.time_s - 1e-6 && (gt = toucher_contact(fr)) != nullptr) break;
    if (gt == nullptr || (e.position_table - gt->point_table).norm() > 0.03f) continue;  // the carrying hand's grip
    ++downs_on_it;
    EXPECT_EQ(e.contact.surface, SurfaceKind::object);
    EXPECT_EQ(e.contact.model_name, "box");
    // Within a fingertip's radius (8 mm) in both frames: the held pose is within ≈ 3.5 mm of the
    // truth (perception's held_object_test), the touch point's own error is ≈ 2-3 mm (Table 4).
    EXPECT_LT((e.position_table - gt->point_table).norm(), 0.008f) << e.position_table.transpose() << " vs " << gt->point_table.transpose();
    // The box is the same after a half turn about its vertical axis (perception reports it
    // ambiguous), so its object frame is known only up to that turn: which of the two yaws
    // recognition picks is a matter of noise (when it picks the other one, the touch on the
    // north side at y = +3 cm is reported at y = −3 cm, 6.3 cm from the truth, with the table-frame
    // point right). The nearer of the true point and its half-turn image.
    const Eigen::Vector3f gt_turned(-gt->point_object.x(), -gt->point_object.y(), gt->point_object.z());
    const bool ambiguous = std::any_of(run.objects.back().begin(), run.objects.back().end(),
                                       [](const perception::TrackedObject& o) { return o.model_name == "box" && o.ambiguous; });
    const float object_err = std::min((e.position_object - gt->point_object).norm(),
                                      ambiguous ? (e.position_object - gt_turned).norm() : std::numeric_limits<float>::infinity());
    EXPECT_LT(object_err, 0.008f) << e.position_object.transpose() << " vs " << gt->point_object.transpose() << (ambiguous ? " (or its half turn)" : "");
    // In the air: the touch point is on the box's side, 7 cm up plus half its 3 cm height.
    EXPECT_GT(e.position_table.z(), 0.07f);
  }
  EXPECT_EQ(downs_on_it, 1) << "exactly one touch goes down where the second hand touches the held box";
}

TEST(TouchSim, TheGroundTruthNamesTheRegionOfEachContact) {
  // The relief map with its shipped region file (sim::region_file finds it for the shipped
  // shape): a touch on the main peak, one on the second peak, one in the valley (no region), and
  // one on the block (no region file: no name). The regions are boxes in model coordinates, so
  // the names must follow the object's pose (placed off the origin and turned by 30°).
  const std::string yaml = R"(
frames: 1
objects:
  - {name: relief, model: relief_map, pose: [-0.10, 0.03, 30]}
  - {name: block, model: box_10x6x3, pose: [0.14, 0.0, 0]}
hands:
  - name: right
    offset: 0.06
    touches:
      - {target: relief, top: [-0.035, 0.012], start: 0.9, dwell: 0.3}
      - {target: relief, top: [0.030, 0.022], start: 2.1, dwell: 0.3}
      - {target: relief, top: [0.0, -0.012], start: 3.3, dwell: 0.3}
      - {target: block, top: [0.0, 0.0], start: 4.5, dwell: 0.3}
)";
  const sim::Scenario sc = sim::parse_scenario(yaml, "regions.yaml");
  const std::filesystem::path file = sim::region_file(sc, 0);
  ASSERT_FALSE(file.empty()) << "scenarios/regions/relief_map.regions.json";
  EXPECT_TRUE(sim::region_file(sc, 1).empty()) << "no region file for the block";
  std::ifstream in(file);
  ASSERT_TRUE(in) << file;
  std::stringstream ss;
  ss << in.rdbuf();
  const RegionSet regions = parse_regions(ss.str(), file.string());
  sim::Simulator plain(sc), named(sc);
  named.set_region_namer(0, [&](const Eigen::Vector3f& p, int triangle) { return regions.region_at(p, -1, triangle); });
  EXPECT_THROW(named.set_region_namer(2, {}), std::out_of_range);
  const char* expected[] = {"peak", "second_peak", "", ""};
  for (size_t t = 0; t < 4; ++t) {
    const double when = sc.hands[0].touches[t].start + 0.1;
    const sim::SceneState a = plain.state_at(when), b = named.state_at(when);
    ASSERT_EQ(a.contacts.size(), 1u);
    ASSERT_EQ(b.contacts.size(), 1u);
    EXPECT_TRUE(b.contacts[0].touching);
    EXPECT_EQ(a.contacts[0].region, "") << "without a namer the simulator names nothing";
    EXPECT_EQ(b.contacts[0].region, expected[t]) << "touch " << t;
    // The name is that of the contact point in the model frame (the namer sees the object frame).
    if (t < 3) {
      EXPECT_EQ(regions.region_at(b.contacts[0].point_object), expected[t]);
    }
  }
}

}  // namespace
}  // namespace flowput::touch
