#pragma once
// Scoring a layout in its user's view (layout_bench `sight`): the simulator renders the table from
// the viewer's eye (sim::Simulator::view) with the layout's elements projected by its projector,
// and the simulator's own hand and arm model (sim::hand_parts) touching an element covers what
// lies behind it from the eye.
#include <vector>

#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "core/pose.hpp"
#include "layout/costs.hpp"
#include "layout/sight.hpp"
#include "sim/simulator.hpp"

namespace flowput::bench {

// A camera at the viewer's eye looking at `target`, and where each of its pixels' rays meets the
// table (z = 0; a far point where it does not).
struct EyeCamera {
  CameraModel camera;
  Pose T_table_eye = Pose::Identity();
  std::vector<Eigen::Vector2f> table_xy;  // per pixel, row-major
};
EyeCamera eye_camera(const Eigen::Vector3f& eye, const Eigen::Vector3f& target, int width, int height, double fov_x_deg);

// Where each projector pixel's ray meets the table (for drawing projector images).
std::vector<Eigen::Vector2f> projector_table_xy(const sim::Simulator& sim);

// The projector image that lights the rectangles white and nothing else.
ColorImage projector_image(const sim::Simulator& sim, const std::vector<Eigen::Vector2f>& projector_xy,
                           const std::vector<layout::RotatedRect>& rects);

// Per rectangle, the share of the eye camera's pixels whose ray meets the table inside it that are
// lit by the projector in the view: `on` (the rectangles projected) brighter than `off` (nothing
// projected) by more than `threshold` (sum of the three channels). Occluded by an object (the
// pixel shows the object) or in the projector's shadow (the table there is not lit): not seen.
std::vector<double> seen_in_view(const EyeCamera& eye, const ColorImage& on, const ColorImage& off,
                                 const std::vector<layout::RotatedRect>& rects, int threshold = 40);

// Per rectangle, the eye camera's pixels whose ray meets the table inside it.
std::vector<int> pixels_in_view(const EyeCamera& eye, const std::vector<layout::RotatedRect>& rects);

// The simulator's hand model touching `touch` (table frame) with the viewer's hand: the fingertip
// on the table, the finger pitched 45° down along the arm, the shoulder 19 cm beside the eye
// (towards the hand) and 15 cm below it.
sim::HandPose touching_hand(const Eigen::Vector2f& touch, const layout::Viewer& viewer);

// The share of the rectangle (10 × 10 points) whose line of sight to the eye passes through one of
// the hand's parts (sim::hand_parts: finger, palm, forearm, upper arm as capsules).
double arm_cover_in_view(const sim::HandPose& hand, const Eigen::Vector3f& eye, const layout::RotatedRect& r);

}  // namespace flowput::bench
