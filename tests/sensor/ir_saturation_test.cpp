// ir_saturation against brute force on the simulator's IR image of a scene: unclipped it has no
// pile at its maximum (none saturated); scaled and clipped at a sensor's ceiling (10-bit, 8-bit,
// 16-bit) the share reported is exactly the share of pixels the clipping put on the ceiling.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>

#include "sensor/ir_saturation.hpp"
#include "sensor/sim_source.hpp"
#include "sim/scenario.hpp"

using namespace flowput;

namespace {

IrImage sim_ir(const char* scenario) {
  sensor::SimSourceConfig c;
  c.real_time = false;
  sensor::SimSource src(sim::load_scenario(sim::resolve_scenario(scenario), {"frames=2"}), c);
  sensor::SensorFrame f;
  EXPECT_TRUE(src.next(f));
  EXPECT_FALSE(f.ir.empty()) << scenario << ": the simulator gives IR";
  return f.ir;
}

// The image as a sensor with that ceiling would give it after `gain`: clipped at the ceiling.
IrImage clipped(const IrImage& ir, double gain, std::uint16_t ceiling, double& share_on_ceiling) {
  IrImage out = ir;
  size_t n = 0;
  for (std::uint16_t& v : out.data) {
    v = static_cast<std::uint16_t>(std::min<double>(ceiling, v * gain));
    n += v == ceiling;
  }
  share_on_ceiling = static_cast<double>(n) / static_cast<double>(out.data.size());
  return out;
}

}  // namespace

TEST(IrSaturation, AnUnclippedImageHasNone) {
  for (const char* s : {"toy_car", "cluttered_table", "relief_map"}) {
    const IrImage ir = sim_ir(s);
    EXPECT_EQ(sensor::ir_saturation(ir), 0.0f) << s;
  }
}

TEST(IrSaturation, TheShareOnTheCeilingOfEveryBitDepth) {
  const IrImage ir = sim_ir("cluttered_table");
  const std::uint16_t top = *std::max_element(ir.data.begin(), ir.data.end());
  ASSERT_GT(top, 0);
  // Ceilings of a 10-bit PS1080, GRAY8 and a 16-bit Kinect v2; gains that put the ceiling at the
  // 50th to 99th percentile of the image.
  std::vector<std::uint16_t> sorted = ir.data;
  std::sort(sorted.begin(), sorted.end());
  for (const std::uint16_t ceiling : {std::uint16_t{1023}, std::uint16_t{255}, std::uint16_t{65535}})
    for (const double q : {0.5, 0.8, 0.95, 0.99}) {
      const std::uint16_t at_q = std::max<std::uint16_t>(1, sorted[static_cast<size_t>(q * (sorted.size() - 1))]);
      double truth = 0;
      const IrImage c = clipped(ir, static_cast<double>(ceiling) / at_q, ceiling, truth);
      ASSERT_GT(truth, 0.005) << "the clipping must make a pile";
      // Exact: the count of pixels equal to the maximum, which is the ceiling here.
      EXPECT_NEAR(sensor::ir_saturation(c), truth, 1e-6) << "ceiling " << ceiling << ", quantile " << q;
    }
}

TEST(IrSaturation, EmptyAndDarkImagesHaveNone) {
  EXPECT_EQ(sensor::ir_saturation(IrImage()), 0.0f);
  EXPECT_EQ(sensor::ir_saturation(IrImage(64, 48, 0)), 0.0f) << "no return at all is not saturation";
  // One bright pixel (a specular glint) is not a pile.
  IrImage glint(512, 424, 300);
  glint.data[1000] = 1023;
  EXPECT_EQ(sensor::ir_saturation(glint), 0.0f);
}
