// Bad input in one layout: an element larger than the free table, one docked to a side with no
// room, beside ordinary ones: each of the two is hidden with its own reason, the others are laid
// out as without them; a viewer outside the room (farther than 5 m) is refused naming it.
#include <gtest/gtest.h>

#include <random>

#include "core/error.hpp"
#include "layout/layout.hpp"
#include "layout/sight.hpp"

namespace flowput::layout {
namespace {

TEST(BadInput, EachGetsItsReasonAndTheRestOfTheLayoutStands) {
  const auto g = surface::TableGrid::covering(-0.4f, -0.3f, 0.4f, 0.3f);
  std::mt19937 rng(31);
  std::uniform_real_distribution<float> jitter(-0.02f, 0.02f);
  for (int trial = 0; trial < 4; ++trial) {
    const cv::Mat1b P(g.rows, g.cols, std::uint8_t{20});
    // Obstacles everywhere but a band 14 cm tall along the south edge and a box around the object.
    cv::Mat1b obs(g.rows, g.cols, std::uint8_t{255});
    const Eigen::Vector2f at(0.1f + jitter(rng), -0.2f + 0.3f * jitter(rng));
    for (int r = 0; r < g.rows; ++r)
      for (int c = 0; c < g.cols; ++c) {
        const Eigen::Vector2f p = g.centre(c, r);
        if (p.y() < -0.16f) obs(r, c) = 0;
        if ((p - at).cwiseAbs().maxCoeff() < 0.02f) obs(r, c) = 255;  // the object itself
        if (p.x() > at.x() + 0.02f && p.y() < -0.16f) obs(r, c) = 255;  // nothing right of it
      }
    const CostMap map(g, P, obs);
    const Eigen::Vector3f eye(0, -0.55f, 0.45f);
    Element poster, docked, label, photo;
    poster.id = "poster", docked.id = "docked", label.id = "label", photo.id = "photo";
    poster.width = 0.30f, poster.height = 0.22f, poster.s_min = 0.9f;  // fits the map, not the free band
    poster.anchor = {-0.2f, -0.22f};
    docked.width = 0.06f, docked.height = 0.03f;
    docked.anchor = at;
    docked.dock_reach = 0.02f;
    docked.dock_dir = dock_direction(DockSide::right, at, eye);  // the right side is walled off
    label.width = 0.06f, label.height = 0.03f;
    label.anchor = at;
    photo.width = 0.08f, photo.height = 0.06f;
    photo.anchor = {-0.25f + jitter(rng), -0.23f};
    LayoutConfig cfg;
    cfg.time_budget_ms = 5000;
    const LayoutResult with = place(map, {poster, docked, label, photo}, cfg);
    const LayoutResult without = place(map, {label, photo}, cfg);
    EXPECT_FALSE(with.elements[0].visible()) << trial;
    EXPECT_NE(with.elements[0].reason.find("no free place"), std::string::npos) << with.elements[0].reason;
    EXPECT_FALSE(with.elements[1].visible()) << trial;
    EXPECT_NE(with.elements[1].reason.find("docking side"), std::string::npos) << with.elements[1].reason;
    EXPECT_EQ(with.status, LayoutStatus::some_hidden);
    for (int k = 0; k < 2; ++k) {
      const PlacedElement& a = with.elements[static_cast<size_t>(k + 2)];
      const PlacedElement& b = without.elements[static_cast<size_t>(k)];
      ASSERT_TRUE(a.visible()) << trial << " " << a.reason;
      EXPECT_TRUE(a.costs.feasible()) << trial;
      // The hidden ones take no room: the others are where they are without them.
      EXPECT_LT((a.pose.centre() - b.pose.centre()).norm(), 1e-4f) << trial << " " << a.id;
    }
  }
}

TEST(BadInput, AViewerOutsideTheRoomIsRefusedNamingIt) {
  const auto g = surface::TableGrid::covering(-0.8f, -0.5f, 0.8f, 0.5f);
  for (const float d : {5.2f, 7.0f, 40.0f}) {
    const Viewer far{"visitor", {0.0f, -d, 0.45f}, Hand::right};
    try {
      check_viewer(g, far);
      ADD_FAILURE() << "a viewer " << d << " m away must be refused";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("visitor"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("outside the room"), std::string::npos) << e.what();
    }
  }
  EXPECT_NO_THROW(check_viewer(g, {"near", {0.0f, -4.9f, 0.45f}, Hand::left}));
}

}  // namespace
}  // namespace flowput::layout
