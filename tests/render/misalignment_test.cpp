#include "render/misalignment.hpp"

#include <gtest/gtest.h>

#include "sim/shapes.hpp"

namespace flowput::render {
namespace {

const Pose kProjector = look_at({0, -0.1f, 2.35f}, {0, 0, 0}, -Eigen::Vector3f::UnitY());

TEST(Misalignment, ZeroWhenDrawnWhereItIs) {
  const TriangleMesh box = sim::box(0.10f, 0.06f, 0.03f);
  const auto pts = top_surface_samples(box, 0.01f);
  EXPECT_EQ(pts.size(), 60u);  // a 10 × 6 grid on the 10 × 6 cm top
  for (const auto& p : pts) EXPECT_NEAR(p.z(), 0.03f, 1e-6f);
  const Pose T = planar_pose(0.1f, 0.05f, 0, 0.4f);
  const Misalignment m = texture_misalignment(box, pts, T, T, kProjector);
  EXPECT_EQ(m.points, 60);
  EXPECT_EQ(m.missed, 0);
  EXPECT_LT(m.max_m, 1e-5);
}

TEST(Misalignment, AShiftOnTheTableIsTheShiftOnTheTop) {
  // The top is a horizontal plane: the ray through where p was drawn meets the moved top at the
  // same table point, i.e. at p − shift in the object (to float precision); points near the
  // leading edge whose light falls off the top are counted as missed.
  const TriangleMesh box = sim::box(0.10f, 0.06f, 0.03f);
  const auto pts = top_surface_samples(box, 0.005f);
  const Pose drawn = planar_pose(0.0f, 0.0f, 0, 0);
  const Pose moved = planar_pose(0.02f, 0.0f, 0, 0);
  const Misalignment m = texture_misalignment(box, pts, drawn, moved, kProjector);
  EXPECT_NEAR(m.median_m, 0.02, 1e-5);
  EXPECT_NEAR(m.max_m, 0.02, 1e-5);
  EXPECT_EQ(m.missed, 4 * 12);  // the 4 columns (2 cm at 5 mm) that now light the table
  // Empty input: nothing measured, nothing invented.
  const Misalignment none = texture_misalignment(box, {}, drawn, moved, kProjector);
  EXPECT_EQ(none.points, 0);
  EXPECT_EQ(none.median_m, 0);
}

}  // namespace
}  // namespace flowput::render
