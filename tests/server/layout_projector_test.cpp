// The served layout and the projector's reach: elements anchored on the table beyond the
// projector's image are laid out where it draws them (checked with the simulator's true
// projector), and the worker's incremental sight masks (HiddenMask) equal the whole recomputation
// (hidden_from) on the heights of every update.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <mutex>
#include <string>

#include "layout/sight.hpp"
#include "sensor/sim_source.hpp"
#include "server/runtime.hpp"
#include "server/server_config.hpp"

namespace fs = std::filesystem;
using namespace flowput;
using namespace flowput::server;

namespace {

sim::Scenario scenario() {
  // A mug and a blob: the projector's and the viewer's shadows are not empty.
  const std::string yaml =
      "name: layout_projector_test\nframes: 100000\ntable: {size: [1.6, 1.0], base: wood}\n"
      "clutter:\n  - {model: mug, pose: [0.0, 0.10, 90], color: [200, 60, 50]}\n"
      "  - {model: blob_medium, pose: [-0.3, -0.1, 20], color: [60, 60, 200]}\n";
  return sim::parse_scenario(yaml, "layout_projector_test.yaml", fs::temp_directory_path());
}

// Anchors beyond the projector's image (about 1.2 × 0.75 m around (0, −0.1) on the 1.6 × 1.0 m
// table): east, west and north of it; the test checks that each one's rectangle at its anchor is
// not wholly inside the image, so that the layout has to move it.
const std::vector<Eigen::Vector2f> kAnchors = {{0.70f, 0.05f}, {-0.68f, -0.25f}, {0.15f, 0.44f}};
const Eigen::Vector2f kSize(0.08f, 0.06f);

ElementSpec element(size_t k) {
  ElementSpec e;
  e.id = "e" + std::to_string(k);
  e.content = std::make_shared<render::RgbaImage>(80, 60, render::Rgba8{40, 160, 220, 255});
  e.size = kSize;
  e.anchor.point = Eigen::Vector3f(kAnchors[k].x(), kAnchors[k].y(), 0);
  return e;
}

// Ground truth: whether all four corners of the rectangle (on the table, z = 0) land inside the
// simulator's true projector image (its outer edge, pixel centres at integers).
// `inset`: metres taken off each side of the rectangle first.
bool corners_in_image(const sim::Simulator& sim, const Eigen::Vector2f& centre, float angle, float scale, float inset = 0) {
  layout::Element le;
  le.width = kSize.x() - 2 * inset / scale, le.height = kSize.y() - 2 * inset / scale;
  const CameraModel& m = sim.projector_camera();
  const Pose T_projector_table = sim.T_table_projector().inverse();
  for (const Eigen::Vector2f& c : layout::element_rect(le, {centre.x(), centre.y(), scale, angle}).corners()) {
    const auto uv = m.project((T_projector_table * Eigen::Vector3f(c.x(), c.y(), 0)).cast<double>());
    if (!uv || uv->x() < -0.5 || uv->y() < -0.5 || uv->x() > m.width - 0.5 || uv->y() > m.height - 0.5) return false;
  }
  return true;
}

// How far (metres, in 0.5 mm steps up to 5 cm) the rectangle reaches beyond the image.
float beyond_image(const sim::Simulator& sim, const Placement& p) {
  float inset = 0;
  while (inset < 0.05f && !corners_in_image(sim, p.centre, p.angle, p.scale, inset)) inset += 0.0005f;
  return inset;
}

struct Served {
  sensor::SimSource* sim = nullptr;
  std::unique_ptr<Runtime> rt;
  // Checked on the worker thread on every update: masks compared, differing, incremental ones.
  std::atomic<int> checked{0}, differing{0}, incremental{0};
  explicit Served(bool with_projector) {
    auto src = std::make_unique<sensor::SimSource>(scenario());
    sim = src.get();
    ServerConfig cfg;
    if (with_projector) cfg.background.projector = {sim->simulator().projector_camera(), sim->simulator().T_table_projector()};
    rt = std::make_unique<Runtime>(std::move(src), cfg, fs::path{});
    const LayoutWorkerConfig& wc = rt->background().config();
    rt->background().set_sight_listener([this, wc](const SightSnapshot& s) {
      int diff = 0;
      bool incr = false;
      if (s.projector_shadow) {
        const Eigen::Vector3f C = wc.projector->T_table_projector.translation();
        diff += cv::countNonZero(*s.projector_shadow != layout::hidden_from(wc.grid, s.heights, C, wc.sight));
      }
      for (size_t i = 0; i < s.viewers.size(); ++i) {
        diff += cv::countNonZero(s.hidden[i].mask() != layout::hidden_from(wc.grid, s.heights, s.viewers[i].eye, wc.sight));
        incr |= !s.hidden[i].stats().full;
      }
      checked += 1;
      differing += diff > 0;
      incremental += incr;
    });
    rt->start();
  }
  ~Served() { rt->stop(); }
  LayoutReport settled(int extra) {
    const std::uint64_t from = rt->scene().layout().updates;
    rt->background().wait_for_updates(from + static_cast<std::uint64_t>(extra), 60);
    return rt->scene().layout();
  }
};

TEST(LayoutProjector, ElementsAreLaidOutInsideTheProjectorsImage) {
  // Control: with no projector known, the layout leaves each element at its anchor, beyond the image.
  {
    Served blind(false);
    for (size_t k = 0; k < kAnchors.size(); ++k) {
      ASSERT_FALSE(corners_in_image(blind.sim->simulator(), kAnchors[k], 0, 1)) << "anchor " << k << " must be beyond the image";
      blind.rt->scene().put_element(element(k), [](int) { return false; });
    }
    const LayoutReport r = blind.settled(4);
    ASSERT_EQ(r.placements.size(), kAnchors.size());
    int outside = 0;
    std::string placed;  // each element's placement, for the message of a failure
    for (const Placement& p : r.placements) {
      outside += p.visible && !corners_in_image(blind.sim->simulator(), p.centre, p.angle, p.scale);
      placed += " " + p.id + (p.visible ? "" : " hidden (" + p.reason + ")") + " at (" + std::to_string(p.centre.x()) + ", " +
                std::to_string(p.centre.y()) + "), anchor (" + std::to_string(p.anchor_table.x()) + ", " +
                std::to_string(p.anchor_table.y()) + ");";
    }
    EXPECT_EQ(outside, static_cast<int>(kAnchors.size()))
        << "the control must place every element beyond the image:" << placed << " layout " << r.status;
  }
  Served s(true);
  const float wc_cell = s.rt->background().config().grid.cell;
  float worst = 0;  // metres beyond the image, over all placements
  for (size_t k = 0; k < kAnchors.size(); ++k) s.rt->scene().put_element(element(k), [](int) { return false; });
  for (int round = 0; round < 3; ++round) {
    const LayoutReport r = s.settled(3);
    ASSERT_EQ(r.placements.size(), kAnchors.size());
    for (const Placement& p : r.placements) {
      ASSERT_TRUE(p.visible) << p.id << ": " << p.reason;
      // A cell is free only when its four corners project inside the image, and a shown
      // rectangle covers no obstacle cell's row centre (layout/costs.hpp): it may reach into the
      // cell straddling the image's edge by less than half a cell, hence one cell of tolerance
      // (4 mm; the anchors are 3–12 cm beyond the edge).
      worst = std::max(worst, beyond_image(s.sim->simulator(), p));
      EXPECT_LE(beyond_image(s.sim->simulator(), p), wc_cell)
          << p.id << " at (" << p.centre.x() << ", " << p.centre.y() << ") reaches beyond the projector's image; layout "
          << r.status;
      // Still near its anchor: moved in from the edge, not thrown anywhere (the image's edge is
      // within 0.25 m of every anchor).
      EXPECT_LT((p.centre - p.anchor_table).norm(), 0.30f) << p.id;
    }
  }
  // The incremental masks are the whole recomputation's, bit for bit, on every update's heights.
  EXPECT_GE(s.checked.load(), 9);
  EXPECT_EQ(s.differing.load(), 0) << "of " << s.checked.load() << " updates";
  // The scene is still and the heights are held against the depth noise (the simulator's
  // Kinect v2 noise is on): after the first update, which draws the projector's and the viewer's
  // masks whole, every mask takes the incremental path, and the status counts them.
  const BackgroundReport b = s.rt->scene().background();
  EXPECT_GE(b.sight_masks, 2u * static_cast<std::uint64_t>(s.checked.load()));
  EXPECT_EQ(b.sight_incremental + 2, b.sight_masks) << "masks drawn whole after the first update";
  std::printf("worst reach beyond the image %.1f mm; sight masks: %d updates checked, %d with an incremental viewer mask; status: %llu of "
              "%llu masks incremental\n",
              worst * 1000, s.checked.load(), s.incremental.load(), static_cast<unsigned long long>(b.sight_incremental),
              static_cast<unsigned long long>(b.sight_masks));
}

}  // namespace
