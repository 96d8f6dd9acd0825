// The arm's shape (layout/arm.hpp) against brute-force geometry (a fine raster of the exact
// disc ∪ rectangle), its orientation and handedness, and the arm terms of the layout's cost
// against counting raster points; a layout with arms covers less of its elements than one without.
#include <gtest/gtest.h>

#include <numbers>
#include <random>

#include "core/angles.hpp"
#include "layout/arm.hpp"
#include "layout/layout.hpp"

namespace flowput::layout {
namespace {


// Area of {p : inside(p)} over the box [lo, hi] by cell centres of a raster of `cell` metres.
template <class F>
double raster_area(const Eigen::Vector2f& lo, const Eigen::Vector2f& hi, double cell, F inside) {
  double n = 0;
  for (double y = lo.y() + 0.5 * cell; y < hi.y(); y += cell)
    for (double x = lo.x() + 0.5 * cell; x < hi.x(); x += cell) n += inside(Eigen::Vector2f(static_cast<float>(x), static_cast<float>(y)));
  return n * cell * cell;
}

bool in_rect(const RotatedRect& r, const Eigen::Vector2f& p) {
  const Eigen::Vector2f u(std::cos(r.alpha), std::sin(r.alpha)), v(-u.y(), u.x());
  const Eigen::Vector2f d = p - r.centre;
  return std::abs(d.dot(u)) <= r.half_w && std::abs(d.dot(v)) <= r.half_h;
}

// Random touch points on a 1.2 × 0.8 m table, eyes at the four default seats' kind of places
// (45 cm up, 10–50 cm beyond an edge, anywhere along it) and both hands.
struct Case {
  Eigen::Vector2f touch;
  Eigen::Vector3f eye;
  Hand hand;
};
Case random_case(std::mt19937& rng) {
  std::uniform_real_distribution<float> x(-0.6f, 0.6f), y(-0.4f, 0.4f), beyond(0.1f, 0.5f), up(0.3f, 0.6f);
  Case c;
  c.touch = {x(rng), y(rng)};
  switch (rng() % 4) {
    case 0: c.eye = {x(rng), -0.4f - beyond(rng), up(rng)}; break;
    case 1: c.eye = {x(rng), 0.4f + beyond(rng), up(rng)}; break;
    case 2: c.eye = {-0.6f - beyond(rng), y(rng), up(rng)}; break;
    default: c.eye = {0.6f + beyond(rng), y(rng), up(rng)}; break;
  }
  c.hand = rng() % 2 ? Hand::right : Hand::left;
  return c;
}

TEST(Arm, AreaMatchesARasterOfTheShape) {
  // The analytic area (disc + rectangle − their lens) against counting 0.5 mm raster cells of the
  // exact shape: the raster's error is of the order of the perimeter (≈ 0.9 m) × a few cells' share
  // of a cell, averaging out along the boundary; 0.3 % of ≈ 250 cm² is 0.75 cm².
  std::mt19937 rng(3);
  for (int k = 0; k < 20; ++k) {
    const Case c = random_case(rng);
    const ArmShape a = arm_shape(c.touch, c.eye, c.hand);
    const double ras = raster_area(a.lo - Eigen::Vector2f(0.01f, 0.01f), a.hi + Eigen::Vector2f(0.01f, 0.01f), 0.0005,
                                   [&](const Eigen::Vector2f& p) { return a.contains(p); });
    EXPECT_NEAR(a.area(), ras, 0.003 * ras) << "case " << k;
    // The disc's polygon has the disc's area (the clipping below relies on it).
    const std::vector<Eigen::Vector2f> disc = a.disc_polygon();
    const std::vector<Eigen::Vector2f> big{{-10, -10}, {10, -10}, {10, 10}, {-10, 10}};
    EXPECT_NEAR(convex_overlap_area(disc, big), kPi * a.hand_radius * a.hand_radius, 1e-6 * a.area());  // float vertices
  }
}

TEST(Arm, CoverOfARectangleMatchesBruteForce) {
  // cover_area (polygon clipping, the disc as an equal-area 16-gon) against counting 0.5 mm raster
  // points in both the exact shape and the rectangle, for rectangles of 2–16 cm at random angles
  // near the arm. Error budget: the equal-area 16-gon's vertices lie 1.3 % of r (0.59 mm) outside
  // the circle, its edges' middles 0.65 % inside, so a rectangle edge cutting the disc along a chord
  // of at most 9 cm is off by ≤ 0.53 cm²; the raster ≈ 0.1 cm² over the boundaries. Bound: 0.7 cm².
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> side(0.02f, 0.16f), ang(-kPi, kPi), along(-0.08f, 0.25f), across(-0.1f, 0.1f);
  int covered = 0;
  for (int k = 0; k < 200; ++k) {
    const Case c = random_case(rng);
    const ArmShape a = arm_shape(c.touch, c.eye, c.hand);
    const Eigen::Vector2f u(std::cos(a.forearm.alpha), std::sin(a.forearm.alpha)), v(-u.y(), u.x());
    const RotatedRect r{a.hand_centre + along(rng) * u + across(rng) * v, 0.5f * side(rng), 0.5f * side(rng), ang(rng)};
    const float ext = r.half_w + r.half_h;
    const Eigen::Vector2f lo = r.centre - Eigen::Vector2f(ext, ext), hi = r.centre + Eigen::Vector2f(ext, ext);
    const double ras = raster_area(lo, hi, 0.0005, [&](const Eigen::Vector2f& p) { return in_rect(r, p) && a.contains(p); });
    EXPECT_NEAR(a.cover_area(r), ras, 0.7e-4) << "case " << k;
    covered += ras > 1e-4;
  }
  EXPECT_GT(covered, 100);  // most cases do overlap (the test is not of empty intersections)
}

TEST(Arm, PointsFromTheTouchTowardsTheViewersSideAndMirrorsWithTheHand) {
  // The footprint (hand and elbow heights 0) leads to the shoulder: a point 20 cm from the touch
  // towards it is covered, one 10 cm the other way is not. As the eye sees it (the default
  // heights), every point of the footprint's disc raised to hand_height and projected from the eye
  // onto the table (similar triangles: p + (p − eye) z / (H − z)) lies in the shape. Left and
  // right hands are mirror images across the line from the touch point to the eye: p in the
  // right hand's shape ⇔ its mirror in the left's, and the cover of a rectangle equals the left's
  // cover of the mirrored rectangle.
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> d(-0.45f, 0.45f), side(0.02f, 0.16f), ang(-kPi, kPi), unit(-1.0f, 1.0f);
  ArmConfig flat;
  flat.hand_height = flat.elbow_height = 0;
  for (int k = 0; k < 50; ++k) {
    const Case c = random_case(rng);
    const ArmShape right = arm_shape(c.touch, c.eye, Hand::right), left = arm_shape(c.touch, c.eye, Hand::left);
    const ArmShape foot = arm_shape(c.touch, c.eye, c.hand, flat);
    const float zh = ArmConfig{}.hand_height, H = c.eye.z();
    const ArmShape& seen = c.hand == Hand::right ? right : left;
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector2f off(unit(rng), unit(rng));
      if (off.norm() > 0.98f) continue;
      const Eigen::Vector2f p = foot.hand_centre + foot.hand_radius * off;
      EXPECT_TRUE(seen.contains(p + (p - c.eye.head<2>()) * (zh / (H - zh)))) << k;
    }
    const Eigen::Vector2f to_eye = (c.eye.head<2>() - c.touch).normalized();
    // The shoulders as arm.hpp defines them: 19 cm to either side of the eye, across the line of sight.
    const Eigen::Vector2f viewer_right(-to_eye.y(), to_eye.x());
    const float so = ArmConfig{}.shoulder_offset;
    const ArmShape foot_r = arm_shape(c.touch, c.eye, Hand::right, flat), foot_l = arm_shape(c.touch, c.eye, Hand::left, flat);
    for (const auto& [arm, shoulder] : {std::pair{&foot_r, Eigen::Vector2f(c.eye.head<2>() + so * viewer_right)},
                                        std::pair{&foot_l, Eigen::Vector2f(c.eye.head<2>() - so * viewer_right)}}) {
      const Eigen::Vector2f to_shoulder = (shoulder - c.touch).normalized();
      EXPECT_TRUE(arm->contains(c.touch + 0.2f * to_shoulder)) << k;
      EXPECT_FALSE(arm->contains(c.touch - 0.1f * to_shoulder)) << k;
    }
    // The right hand's disc lies right of the line as the viewer sees it, the left's left of it
    // (the projection from the eye moves it along that line, not across).
    EXPECT_GT((right.hand_centre - c.touch).dot(viewer_right), 0.0f) << k;
    EXPECT_LT((left.hand_centre - c.touch).dot(viewer_right), 0.0f) << k;
    auto mirror = [&](const Eigen::Vector2f& p) {
      const Eigen::Vector2f q = p - c.touch;
      return Eigen::Vector2f(c.touch + 2 * q.dot(to_eye) * to_eye - q);
    };
    int disagree = 0;
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector2f p = c.touch + Eigen::Vector2f(d(rng), d(rng));
      disagree += right.contains(p) != left.contains(mirror(p));
    }
    EXPECT_LE(disagree, 1) << k;  // only a point within rounding of the boundary may differ
    const RotatedRect r{c.touch + Eigen::Vector2f(d(rng), d(rng)) * 0.3f, 0.5f * side(rng), 0.5f * side(rng), ang(rng)};
    const float line = std::atan2(to_eye.y(), to_eye.x());
    const RotatedRect rm{mirror(r.centre), r.half_w, r.half_h, 2 * line - r.alpha};
    EXPECT_NEAR(right.cover_area(r), left.cover_area(rm), 2e-6 + 1e-3 * right.cover_area(r)) << k;  // float rounding of the clipping
  }
}

// A uniform table map of 0.8 × 0.6 m with one viewer at the south.
struct Table {
  surface::TableGrid g = surface::TableGrid::covering(-0.4f, -0.3f, 0.4f, 0.3f);
  cv::Mat1b P = cv::Mat1b(g.rows, g.cols, std::uint8_t{20});
};

TEST(Arm, CostTermsMatchCountingRasterPoints) {
  // The layout's c_arm and c_arm_self of each element against raster counts: the element's own
  // area under its arm, and the others' area under its arm plus its area under theirs, as shares of
  // its area (raster 0.5 mm; the bound as in CoverOfARectangleMatchesBruteForce per clipped pair).
  std::mt19937 rng(21);
  std::uniform_real_distribution<float> x(-0.3f, 0.3f), y(-0.2f, 0.2f), w(0.05f, 0.12f), a(-0.6f, 0.6f);
  for (int trial = 0; trial < 6; ++trial) {
    Table t;
    CostMap map(t.g, t.P, cv::Mat());
    const Viewer v{"south", {x(rng), -0.55f, 0.45f}, trial % 2 ? Hand::left : Hand::right};
    map.set_viewers({v});
    std::vector<Element> es(3);
    std::vector<ElementPose> poses;
    for (size_t i = 0; i < es.size(); ++i) {
      es[i].id = "e" + std::to_string(i);
      es[i].width = w(rng), es[i].height = 0.7f * w(rng);
      es[i].viewer = 0;
      es[i].touch = {0.3f * es[i].width * (rng() % 2 ? 1.0f : -1.0f), 0};
      es[i].alpha_min = -kPi, es[i].alpha_max = kPi;
      // Close together so that arms reach the others (within 20 cm of the first), but feasible:
      // apart by the layout's gap and on the map (an infeasible pose is scored by its penalty, not its arm).
      for (;;) {
        const ElementPose cand = i == 0 ? ElementPose{x(rng), y(rng), 1, a(rng)}
                                        : ElementPose{poses[0].x + 0.5f * x(rng), poses[0].y + 0.5f * y(rng), 1, a(rng)};
        bool apart = true;
        for (const auto& corner : element_rect(es[i], cand).corners())  // and on the map
          apart = apart && std::abs(corner.x()) < 0.39f && std::abs(corner.y()) < 0.29f;
        for (size_t j = 0; j < i; ++j)
          apart = apart && !rects_intersect(element_rect(es[i], cand, 0.003f), element_rect(es[j], poses[j], 0.003f));
        if (apart) {
          poses.push_back(cand);
          break;
        }
      }
    }
    const CostConfig cc;
    std::vector<ArmShape> arms;
    for (size_t i = 0; i < es.size(); ++i) arms.push_back(arm_shape(touch_point(es[i], poses[i]), v.eye, v.hand, cc.arm));
    // total_cost places them in order: element i sees 0..i−1 as the others.
    double total_arm = 0, tol = 0;
    auto cover = [&](const RotatedRect& r, const ArmShape& arm) {  // raster of r ∩ arm, 0.5 mm
      const float ext = r.half_w + r.half_h;
      return raster_area(r.centre - Eigen::Vector2f(ext, ext), r.centre + Eigen::Vector2f(ext, ext), 0.0005,
                         [&](const Eigen::Vector2f& p) { return in_rect(r, p) && arm.contains(p); });
    };
    for (size_t i = 0; i < es.size(); ++i) {
      const RotatedRect ri = element_rect(es[i], poses[i]);
      const double area = 4.0 * ri.half_w * ri.half_h;
      const double self = cover(ri, arms[i]);
      double others = 0;
      for (size_t j = 0; j < i; ++j) others += cover(element_rect(es[j], poses[j]), arms[i]) + cover(ri, arms[j]);
      total_arm += std::min(1.0, others / area) + std::min(1.0, self / area);
      tol += (1.0 + 2.0 * static_cast<double>(i)) * 0.7e-4 / area;  // 0.7 cm² a clipped pair, as in CoverOfARectangle...
    }
    // total_cost = Σ weighted; weighted = the usual terms + arm_weight (c_arm + c_arm_self): the
    // difference of the total with arms and without (no viewers) is the arm terms alone.
    CostMap no_arms(t.g, t.P, cv::Mat());
    const double with = total_cost(map, es, poses, cc), without = total_cost(no_arms, es, poses, cc);
    EXPECT_NEAR(with - without, total_arm, tol) << "trial " << trial;
    // Of the viewer's own element, a touch puts part of it under the hand.
    EXPECT_GT(total_arm, 0.05) << "trial " << trial;
  }
}

TEST(Arm, LayoutKeepsElementsFromUnderEachOthersArms) {
  // Four touched elements anchored around one point, the viewer south of them. Laid out without
  // arms (no viewers on the map), the elements sit in a ring around the anchor, some on the
  // viewer's side of others (under their arms); with arms, the layout's arm share (scored with the
  // arms) must be lower, over several seeds, anchors and both hands.
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> x(-0.2f, 0.2f), y(-0.1f, 0.1f);
  double sum_with = 0, sum_without = 0;
  for (int trial = 0; trial < 6; ++trial) {
    Table t;
    const Viewer v{"south", {x(rng), -0.55f, 0.45f}, trial % 2 ? Hand::left : Hand::right};
    const Eigen::Vector2f anchor(x(rng), y(rng));
    std::vector<Element> es(4);
    for (size_t i = 0; i < es.size(); ++i) {
      es[i].id = "e" + std::to_string(i);
      es[i].width = 0.08f, es[i].height = 0.05f;
      es[i].anchor = anchor;
      es[i].viewer = 0;
    }
    CostMap with_arms(t.g, t.P, cv::Mat()), without_arms(t.g, t.P, cv::Mat());
    with_arms.set_viewers({v});
    auto arm_share = [&](const LayoutResult& r) {
      for (const auto& pe : r.elements) EXPECT_TRUE(pe.visible());
      // Score both layouts with the arms: Σ c_arm of the shown poses.
      std::vector<ElementPose> poses;
      for (const auto& pe : r.elements) poses.push_back(pe.pose);
      CostConfig cc;
      return total_cost(with_arms, es, poses, cc) - total_cost(without_arms, es, poses, cc);
    };
    LayoutConfig cfg;
    cfg.time_budget_ms = 1000;
    const double w = arm_share(place(with_arms, es, cfg)), wo = arm_share(place(without_arms, es, cfg));
    EXPECT_LE(w, wo + 1e-9) << "trial " << trial;
    sum_with += w, sum_without += wo;
  }
  EXPECT_LT(sum_with, 0.8 * sum_without);  // and clearly lower overall
}

}  // namespace
}  // namespace flowput::layout
