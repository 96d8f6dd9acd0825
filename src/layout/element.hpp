#pragma once
// A UI element to be placed on the table (§5.2): its size, what it belongs to (the anchor), the
// user it faces, its bounds, weights and priority; and its pose v = (x, y, s, α).
//
// Frames and units: table frame (metres, z up; DESIGN.md), angles in radians counter-clockwise
// from table +x. An element at α = 0 has its width along table +x and reads upright for a user
// on the south side (−y), looking north. A user on the east side (+x) faces α = +π/2.
// Value types; no state.
#include <Eigen/Core>
#include <numbers>
#include <string>
#include <vector>

namespace flowput::layout {

// v = (x, y, s, α): centre (table frame, metres), scale (1 = the element's own size), rotation.
struct ElementPose {
  float x = 0, y = 0;  // metres
  float s = 1;         // dimensionless
  float alpha = 0;     // radians
  Eigen::Vector2f centre() const { return {x, y}; }
};

struct Element {
  std::string id;                           // unique within one layout
  float width = 0.10f, height = 0.075f;     // metres at scale 1 (> 0)
  Eigen::Vector2f anchor = Eigen::Vector2f::Zero();  // table frame, metres: what it belongs to
  float preferred_scale = 1.0f;             // s_d (§5.2.1 "Scale")
  float s_min = 0.6f, s_max = 1.0f;         // hard bounds on s, 0 < s_min ≤ s_d ≤ s_max
  float alpha_min = -std::numbers::pi_v<float> / 4;  // radians, hard bounds on α (absolute, table frame)
  float alpha_max = std::numbers::pi_v<float> / 4;   //   α_min ≤ facing ≤ α_max is not required
  float facing = 0.0f;                      // α_d: radians, the angle that faces its user (0 = south user)
  float w_P = 1, w_pos = 1, w_angle = 1, w_scale = 1;  // cost weights (§5.2, all 1 by default), ≥ 0
  float w_stability = 1;                    // ≥ 0: scales LayoutConfig::hysteresis for this element (2 = twice as reluctant to move, 0 = moves for any gain)
  int priority = 0;                         // higher is placed first and hidden last
  int viewer = -1;                          // whose sight it must be in: index of the CostMap's hidden-cell masks (CostMap::set_hidden); −1 = none
  // Docking (Desktopography's "dock to an object's side"): a unit direction in the table frame from
  // the anchor to the side it sits on (layout/sight.hpp dock_direction: left, right, front, back as
  // its viewer sees them), and how far the object's outline is from the anchor that way (metres).
  // Docked, c_pos is the distance to the spot just beyond the outline on that side, and its centre
  // must stay within CostConfig::dock_wedge of the direction. Zero: not docked.
  Eigen::Vector2f dock_dir = Eigen::Vector2f::Zero();
  float dock_reach = 0;
  // Whether its viewer touches it (then their arm covers part of the table, layout/arm.hpp), and
  // where (element frame at scale 1, metres from its centre along its width and height).
  bool touched = true;
  Eigen::Vector2f touch = Eigen::Vector2f::Zero();
  bool pinned = false;                      // stays where it is and is an obstacle for the others
};

}  // namespace flowput::layout
