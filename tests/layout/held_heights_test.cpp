// The held height map (layout/held_heights.hpp) on the simulator's noisy depth, through the
// table map the server builds (surface::TableMapper, 4 mm cells): a still scene changes almost
// no tall column per frame, so HiddenMask takes its incremental path; an object moved by 1–2 cm
// changes, in that very frame, the cells its footprint left and entered (the noise-free
// simulator's heights before and after); the masks on the held map are hidden_from's bit for bit.
#include <gtest/gtest.h>

#include <random>

#include "core/error.hpp"
#include "layout/held_heights.hpp"
#include "layout/sight.hpp"
#include "sim/simulator.hpp"
#include "surface/table_map.hpp"

namespace flowput::layout {
namespace {

const surface::TableGrid kGrid = surface::TableGrid::covering(-0.8f, -0.5f, 0.8f, 0.5f, 0.004f);  // the server's table map

sim::Scenario scene(const std::string& preset, std::uint64_t seed, bool noise) {
  sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("cluttered_table"));
  sc.hands.clear();
  sc.frames = 100;
  sc.seed = seed;
  sc.camera.noise = depth_noise_preset(preset);
  sc.camera.noise.enabled = noise;
  return sc;
}

cv::Mat1f table_heights(const sim::Simulator& sim, surface::TableMapper& mapper, int frame, const sim::SceneOverrides& ov) {
  BopFrame f;
  sim.frame(frame, ov, f);
  surface::TableMap m;
  mapper.build(f.depth, f.rgb, f.ir, m);
  return m.height;
}

float z_or_table(float h) { return std::isfinite(h) ? h : 0.0f; }


TEST(HeldHeights, StillSceneChangesAlmostNothingAndAMovedObjectChangesAtOnce) {
  for (const std::string preset : {"kinect_v2", "real_desk"})
    for (std::uint64_t seed : {11u, 12u, 13u}) {
      SCOPED_TRACE(preset + " seed " + std::to_string(seed));
      const sim::Simulator sim(scene(preset, seed, true)), clean(scene(preset, seed, false));
      // Oracle, named: the true table pose maps the frames. The test is about the dead-band over
      // a height map, not the table fit (perception's tests earn that from the frames).
      surface::TableMapper mapper(kGrid, sim.depth_camera(), sim.T_table_camera());
      const DepthNoiseConfig noise = depth_noise_preset(preset);
      // σ at the image centre and normal incidence: the camera's nominal noise at each range.
      const cv::Mat1f sigma =
          range_sigma(kGrid, sim.T_table_camera().translation(), [&](float z) { return axial_sigma(noise, z, 1.0f, 0.0f); });
      const HeightHoldConfig hc;
      HeldHeights held(hc);
      const SightConfig sc;
      HiddenMask viewer(sc), projector(sc);
      const Eigen::Vector3f eye = seat(kGrid, "south").eye, lamp = sim.T_table_projector().translation();
      std::mt19937 rng(static_cast<std::uint32_t>(seed));
      sim::SceneOverrides ov;
      constexpr int kWarm = 3, kStill = 10;
      int incremental = 0, masks = 0;
      double share_sum = 0, share_max = 0;
      auto check_masks = [&](const cv::Mat1f& h) {
        viewer.update(kGrid, h, eye);
        projector.update(kGrid, h, lamp);
        ASSERT_EQ(cv::countNonZero(viewer.mask() != hidden_from(kGrid, h, eye, sc)), 0);
        ASSERT_EQ(cv::countNonZero(projector.mask() != hidden_from(kGrid, h, lamp, sc)), 0);
      };
      int frame = 0;
      for (; frame < kWarm + kStill; ++frame) {
        const cv::Mat1f& h = held.update(table_heights(sim, mapper, frame, ov), sigma);
        check_masks(h);
        if (frame < kWarm) continue;
        int tall = 0;
        for (int r = 0; r < h.rows; ++r)
          for (int c = 0; c < h.cols; ++c) tall += h(r, c) >= sc.min_height;
        const double share = static_cast<double>(held.stats().changed_tall) / std::max(tall, 1);
        share_sum += share, share_max = std::max(share_max, share);
        masks += 2;
        incremental += !viewer.stats().full + !projector.stats().full;
      }
      // "A few %": the mean share of the tall columns changed per still frame under 3 %, none
      // over 5 % (measured 1.8–2.7 %; without the band over 100 %: every tall cell changes, and
      // the table's noise crosses min_height).
      EXPECT_LT(share_sum / kStill, 0.03);
      EXPECT_LT(share_max, 0.05);
      EXPECT_EQ(incremental, masks) << "every still frame's masks redraw only what changed";

      // Move one of the tangibles by 1–2 cm in a random direction.
      const size_t k = static_cast<size_t>(seed % sim.scenario().objects.size());
      const float a = std::uniform_real_distribution<float>(0, 6.2832f)(rng), d = std::uniform_real_distribution<float>(0.01f, 0.02f)(rng);
      surface::TableMapper clean_mapper(kGrid, clean.depth_camera(), clean.T_table_camera());
      const cv::Mat1f before = table_heights(clean, clean_mapper, frame, ov);
      Pose T = sim.state_at(0).T_table_object[k];
      T.translation() += Eigen::Vector3f(d * std::cos(a), d * std::sin(a), 0.0f);
      ov.T_table_object[k] = T;
      const cv::Mat1f after = table_heights(clean, clean_mapper, frame, ov);
      const cv::Mat1f measured = table_heights(sim, mapper, frame, ov);
      const cv::Mat1f& h = held.update(measured, sigma);
      check_masks(h);
      // The cells it left and entered: the noise-free height changed by more than 1 cm (the
      // objects are 2 cm tall and more; 1 cm is over 7 σ at this range). Each must now hold this
      // frame's measurement to within the band (real_desk's table is warped by millimetres, so
      // the measurement, not the noise-free height, is the reference). A lag of one frame would
      // leave none of them; a lone cell at a corner of the strip (fewer than `support`
      // neighbours changed) may stay: 95 % (measured 97–100 %).
      int truth = 0, taken = 0;
      for (int r = 0; r < h.rows; ++r)
        for (int c = 0; c < h.cols; ++c) {
          if (std::abs(z_or_table(before(r, c)) - z_or_table(after(r, c))) <= 0.01f) continue;
          ++truth;
          const float band = std::max(hc.min_band, hc.sigmas * sigma(r, c));
          const bool ok = std::abs(h(r, c) - z_or_table(measured(r, c))) <= band;
          taken += ok;
        }
      ASSERT_GT(truth, 20) << "object " << k << " moved " << d << " m";
      EXPECT_GE(static_cast<double>(taken) / truth, 0.95) << taken << " of " << truth << " cells";
      std::printf("%s seed %llu: still frames change %.2f %% of the tall columns (worst %.2f %%), %d of %d masks incremental; moved %s "
                  "%.1f cm: %d of %d cells taken at once\n",
                  preset.c_str(), static_cast<unsigned long long>(seed), 100 * share_sum / kStill, 100 * share_max, incremental, masks,
                  sim.scenario().objects[k].name.c_str(), 100 * d, taken, truth);
    }
}

TEST(HeldHeights, BandAndSupportOnSyntheticMaps) {
  // A flat map, σ 1 mm: band 4 mm. A lone cell beyond it is kept (no neighbours); a 3 × 3 patch is
  // taken; a change within the band never is; NaN is the table.
  const surface::TableGrid g = surface::TableGrid::covering(-0.05f, -0.05f, 0.05f, 0.05f, 0.004f);
  const cv::Mat1f sigma(g.rows, g.cols, 0.001f);
  HeldHeights held;
  cv::Mat1f m(g.rows, g.cols, 0.0f);
  m(3, 3) = std::nanf("");
  EXPECT_EQ(held.update(m, sigma)(3, 3), 0.0f);
  EXPECT_TRUE(held.stats().whole);
  m(5, 5) = 0.05f;                                  // alone
  m(10, 10) = 0.0039f;                              // within the band
  m(cv::Rect(15, 15, 3, 3)).setTo(0.02f);           // a patch
  const cv::Mat1f& h = held.update(m, sigma);
  EXPECT_FALSE(held.stats().whole);
  EXPECT_EQ(h(5, 5), 0.0f);
  EXPECT_EQ(h(10, 10), 0.0f);
  for (int r = 15; r < 18; ++r)
    for (int c = 15; c < 18; ++c) EXPECT_EQ(h(r, c), 0.02f) << r << ", " << c;
  EXPECT_EQ(held.stats().changed, 9);
  EXPECT_EQ(held.stats().changed_tall, 9);
  // support 0: every cell on its own.
  HeldHeights alone(HeightHoldConfig{4.0f, 0.002f, 0});
  m(5, 5) = 0;
  alone.update(m, sigma);
  m(5, 5) = 0.05f;
  EXPECT_EQ(alone.update(m, sigma)(5, 5), 0.05f);
  EXPECT_THROW(held.update(m, cv::Mat1f(3, 3, 0.001f)), InputError);
}

}  // namespace
}  // namespace flowput::layout
