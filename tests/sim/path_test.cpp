#include "sim/path.hpp"

#include <gtest/gtest.h>

namespace flowput::sim {
namespace {

TEST(Path, WalksAtItsSpeedAndHeadsAlongIt) {
  const Path p({{0, 0}, {1, 0}, {1, 1}}, 0.25f, 2.0f);
  EXPECT_FLOAT_EQ(p.length(), 2.0f);
  EXPECT_FLOAT_EQ(p.end_time(), 10.0f);
  EXPECT_FALSE(p.at(1.0f).moving);
  EXPECT_TRUE(p.at(1.0f).position.isApprox(Eigen::Vector2f(0, 0)));
  const PathState s = p.at(4.0f);  // 0.5 m along
  EXPECT_TRUE(s.moving);
  EXPECT_NEAR(s.position.x(), 0.5f, 1e-6);
  EXPECT_NEAR(s.heading, 0.0f, 1e-6);
  const PathState s2 = p.at(8.0f);  // 1.5 m along: on the second leg, heading +y
  EXPECT_NEAR(s2.position.y(), 0.5f, 1e-6);
  EXPECT_NEAR(s2.heading, M_PI / 2, 1e-6);
  EXPECT_FALSE(p.at(11.0f).moving);
  EXPECT_TRUE(p.at(11.0f).position.isApprox(Eigen::Vector2f(1, 1)));
}

TEST(Path, RejectsBadPaths) {
  EXPECT_THROW(Path({{0, 0}}, 0.1f), std::invalid_argument);
  EXPECT_THROW(Path({{0, 0}, {1, 0}}, 0.0f), std::invalid_argument);
  EXPECT_THROW(Path({{0, 0}, {0, 0}}, 0.1f), std::invalid_argument);
}

TEST(Path, PaperTestPathIs215cmWithAHalfTurn) {
  const Path p(paper_test_path(), 0.1f);
  // §8.2: 215 cm. The polyline approximates the arc with 2 mm chords (relative error ~1e-5)
  // and the bow of the "nearly straight" part adds < 0.1 mm: 1 mm tolerance.
  EXPECT_NEAR(p.length(), 2.15f, 0.001f);
  // Heading turns by 180° between the straight part and the sloped part.
  const float h0 = p.at(2.0f).heading, h1 = p.at(p.end_time() - 1.0f).heading;
  float turn = std::abs(h1 - h0);
  if (turn > M_PI) turn = 2 * M_PI - turn;
  EXPECT_NEAR(turn, M_PI - std::atan2(0.20f, std::sqrt(0.936f * 0.936f - 0.04f)), 0.02);
  // The path stays on a 1.6 × 1.0 m table.
  for (const auto& w : paper_test_path()) {
    EXPECT_LT(std::abs(w.x()), 0.8f);
    EXPECT_LT(std::abs(w.y()), 0.5f);
  }
}

TEST(Path, ArcPointsLieOnTheCircle) {
  const auto pts = arc({1, 2}, 0.3f, 0, static_cast<float>(M_PI), 0.01f);
  EXPECT_GE(pts.size(), 94u);
  for (const auto& q : pts) EXPECT_NEAR((q - Eigen::Vector2f(1, 2)).norm(), 0.3f, 1e-6);
}

TEST(Path, LiftsAndTiltsAlongA3dPath) {
  // Up 0.3 m on the spot, 0.4 m along +y at that height, down again: 1 m of path at 0.1 m/s.
  const Path p({{0, 0}, {0, 0}, {0, 0.4f}, {0, 0.4f}}, {0, 0.3f, 0.3f, 0}, {0, 0.2f, 0.2f, 0}, 0.1f);
  EXPECT_FLOAT_EQ(p.length(), 1.0f);  // the vertical legs count: a lift takes time
  const PathState up = p.at(1.5f);    // halfway up
  EXPECT_NEAR(up.height, 0.15f, 1e-6);
  EXPECT_NEAR(up.tilt, 0.1f, 1e-6);
  EXPECT_TRUE(up.position.isApprox(Eigen::Vector2f(0, 0)));
  EXPECT_NEAR(up.heading, M_PI / 2, 1e-6);  // a vertical leg heads like the next leg across
  const PathState across = p.at(5.0f);      // 0.2 m along the top leg
  EXPECT_NEAR(across.position.y(), 0.2f, 1e-6);
  EXPECT_NEAR(across.height, 0.3f, 1e-6);
  const PathState down = p.at(8.5f);        // halfway down: heading of the leg before it
  EXPECT_NEAR(down.height, 0.15f, 1e-6);
  EXPECT_NEAR(down.heading, M_PI / 2, 1e-6);
  EXPECT_NEAR(p.at(20.0f).height, 0.0f, 1e-6);
  EXPECT_THROW(Path({{0, 0}, {1, 0}}, {0, -0.1f}, {0, 0}, 0.1f), std::invalid_argument);  // below the table
  EXPECT_THROW(Path({{0, 0}, {1, 0}}, {0}, {0, 0}, 0.1f), std::invalid_argument);         // one height short
}

}  // namespace
}  // namespace flowput::sim
