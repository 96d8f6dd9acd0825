// body_cells and BodyHeldP (surface/body_cover.hpp): the cells a hand covers, under it and in the
// camera's shadow of it, against the geometry done by hand; and P there held from before the hand.
#include <gtest/gtest.h>

#include <random>

#include "surface/body_cover.hpp"

namespace flowput::surface {
namespace {

TEST(BodyCells, MarksThePointAndWhereTheCameraRayThroughItMeetsTheTable) {
  const TableGrid g = TableGrid::covering(-0.4f, -0.3f, 0.4f, 0.3f, 0.004f);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> x(-0.3f, 0.3f), y(-0.2f, 0.2f), z(0.01f, 0.15f);
  const Eigen::Vector3f camera(0.05f, -0.1f, 1.2f);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3f p(x(rng), y(rng), z(rng));
    const cv::Mat1b m = body_cells(g, std::vector<Eigen::Vector3f>{p}, camera, 0.004f);
    ASSERT_EQ(m.rows, g.rows);
    // The shadow by similar triangles: the ray from the camera through p, scaled to z = 0.
    const float k = camera.z() / (camera.z() - p.z());
    const Eigen::Vector2f shadow = camera.head<2>() + k * (p.head<2>() - camera.head<2>());
    auto at = [&](const Eigen::Vector2f& q) {
      const Eigen::Vector2f c = g.to_cell(q);
      return m(static_cast<int>(c.y()), static_cast<int>(c.x()));
    };
    EXPECT_EQ(at(p.head<2>()), 255) << trial;
    EXPECT_EQ(at(shadow), 255) << trial;
    // Grown by the margin (one cell here, an ellipse of radius 1): nothing 3 cells from both marks.
    const Eigen::Vector2f away = p.head<2>() + 3 * g.cell * (p.head<2>() - shadow).normalized();
    if ((away - shadow).norm() > 3 * g.cell) {
      EXPECT_EQ(at(away), 0) << trial;
    }
  }
  EXPECT_TRUE(body_cells(g, {}, camera, 0.02f).empty());
}

TEST(BodyHeldP, CoveredCellsKeepTheirValueFromBeforeTheBodyTheRestFollowTheMeasurement) {
  const cv::Mat1b before(40, 60, std::uint8_t{30});
  cv::Mat1b body(40, 60, std::uint8_t{0});
  body(cv::Rect(10, 5, 20, 15)).setTo(255);
  BodyHeldP held;
  cv::Mat1b out = held.apply(before, cv::Mat1b());  // no body: P as measured
  EXPECT_EQ(cv::countNonZero(out != before), 0);
  cv::Mat1b with_hand(40, 60, std::uint8_t{90});  // the hand's edges: P turns bad everywhere it is measured
  out = held.apply(with_hand, body);
  EXPECT_EQ(cv::countNonZero((out != 30) & body), 0);    // under the body: held from before
  EXPECT_EQ(cv::countNonZero((out != 90) & ~body), 0);   // elsewhere: this frame's
  // The hand stays two frames: still the value from before it came, not the first frame's.
  out = held.apply(cv::Mat1b(40, 60, std::uint8_t{120}), body);
  EXPECT_EQ(cv::countNonZero((out != 30) & body), 0);
  // It lifts: P as measured again everywhere.
  out = held.apply(cv::Mat1b(40, 60, std::uint8_t{50}), cv::Mat1b());
  EXPECT_EQ(cv::countNonZero(out != 50), 0);
  // A body mask of another size is no body.
  out = held.apply(cv::Mat1b(40, 60, std::uint8_t{70}), cv::Mat1b(10, 10, std::uint8_t{255}));
  EXPECT_EQ(cv::countNonZero(out != 70), 0);
}

}  // namespace
}  // namespace flowput::surface
