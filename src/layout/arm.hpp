#pragma once
// The table a user's hand and forearm cover when they touch a point: the circle-and-rectangle
// occlusion shape of Vogel & Casiez (CHI 2012, "Hand occlusion on a multi-touch tabletop"), in
// the table plane, oriented from the touch point towards the user's shoulder and offset by
// handedness.
//
//   shoulder  s = eye (horizontal) + side · shoulder_offset · right   (right: the viewer's right
//               looking at the touch point; side = +1 right hand, −1 left hand)
//   hand      a disc of hand_radius centred hand_offset from the touch point t towards s, and
//               hand_lateral to the hand's outer side (the palm lies beside the index finger)
//   forearm   a rectangle forearm_width wide, from the disc's centre (the wrist) forearm_length
//               towards s (the elbow)
//   as seen   the hand and wrist are hand_height above the table, the elbow elbow_height: what
//               they hide from the eye (H above the table) is their projection from the eye, a
//               point at height z above p falling at p + (p − eye) z / (H − z) and the disc and
//               the forearm's width scaled by H / (H − z). The disc stays a disc, the forearm a
//               rectangle from the disc's centre: the shape is the paper's, placed as the eye sees it.
//
// ArmConfig (in layout/costs.hpp, CostConfig::arm) holds the dimensions. They are anthropometric (adult means, ANSUR II 2012 summary statistics, rounded):
// hand breadth 7.8–8.9 cm with the curled fingers and thumb → a 9 cm disc; index finger plus half
// the palm ≈ 13 cm along a hand pitched down ≈ 55° → ≈ 7 cm on the table; forearm breadth
// 6–8 cm → 7 cm; wrist to elbow ≈ 27 cm; biacromial breadth 36–41 cm → the shoulder 19 cm beside
// the eye; the hand 6 cm above the table at the wrist when pointing (hand thickness ≈ 3 cm, pitched),
// the forearm rising ≈ 20° to the elbow (15 cm). The paper's own fitted parameters are not used
// (they were not available here).
//
// Frames and units: table frame, metres. Value types and pure functions; thread safe.
#include <Eigen/Core>

#include <array>
#include <vector>

#include "layout/element.hpp"

#include "layout/costs.hpp"
#include "layout/sight.hpp"

namespace flowput::layout {

// A rectangle with its axes, corners and bounding box worked out once (for many cover_area calls).
struct RectGeometry {
  RotatedRect r;
  Eigen::Vector2f u = Eigen::Vector2f::UnitX(), v = Eigen::Vector2f::UnitY();  // along its width, its height
  std::array<Eigen::Vector2f, 4> corners{};  // counter-clockwise (as RotatedRect::corners)
  Eigen::Vector2f lo = Eigen::Vector2f::Zero(), hi = Eigen::Vector2f::Zero();
  explicit RectGeometry(const RotatedRect& rect = {});
};

// One arm on the table: the hand's disc and the forearm's rectangle.
struct ArmShape {
  Eigen::Vector2f touch = Eigen::Vector2f::Zero();  // where the finger touches
  Eigen::Vector2f hand_centre = Eigen::Vector2f::Zero();
  float hand_radius = 0;
  RotatedRect forearm;                          // from the wrist towards the shoulder
  Eigen::Vector2f lo = Eigen::Vector2f::Zero(), hi = Eigen::Vector2f::Zero();  // bounding box

  bool contains(const Eigen::Vector2f& p) const;  // the exact shape (disc ∪ rectangle)
  double area() const;                            // of the exact shape (analytic)
  // Area of this shape ∩ the rectangle (square metres). The disc is clipped as a regular polygon
  // of the same area (ArmConfig::circle_sides), in the arm's own frame where it and its overlap
  // with the forearm are the same for every arm; tests/layout/arm_test.cpp bounds the difference
  // to the exact shape.
  double cover_area(const RotatedRect& r) const { return cover_area(RectGeometry(r)); }
  double cover_area(const RectGeometry& r) const;
  // The disc's polygon in the table frame (counter-clockwise).
  std::vector<Eigen::Vector2f> disc_polygon() const;

  // The arm's frame: origin at the hand's centre, x towards the shoulder; its polygons there.
  struct Local;
  const Local* local = nullptr;
  float cos_f = 1, sin_f = 0;
  std::array<Eigen::Vector2f, 4> forearm_corners{};  // counter-clockwise
};

// The arm of a viewer with eye `eye` and hand `hand` touching `touch`.
ArmShape arm_shape(const Eigen::Vector2f& touch, const Eigen::Vector3f& eye, Hand hand, const ArmConfig& cfg = {});

// The area of the intersection of two convex counter-clockwise polygons (square metres).
double convex_overlap_area(const std::vector<Eigen::Vector2f>& a, const std::vector<Eigen::Vector2f>& b);
// The touch point of an element at pose v: its centre plus Element::touch (element frame, scaled).
Eigen::Vector2f touch_point(const Element& e, const ElementPose& v);

}  // namespace flowput::layout
