#pragma once
// Objects resting on a table top that is not a plane (the real_desk preset's warp,
// sim/desk_errors.hpp: TableWarp): where a rigid object placed on the nominal plane z = 0 really
// stands.
//
// The object's footprint (the points of its mesh within a band of its lowest point, in its
// resting orientation) is placed at its nominal pose; the table top's height under each footprint
// point is read from the warp; a plane fitted (least squares) to the table under the footprint
// gives the object's tilt, about the footprint's centre; the object is then raised or lowered so
// that its footprint meets the table at its highest point and enters it nowhere. That is the rest
// of a rigid body on a smooth, gently curved surface to within the table's curvature over the
// footprint (the real_desk warp: hundredths of a millimetre over 10 cm); across a board step the
// object stands on the higher board's edge, tilted by the plane fit rather than by the exact
// three-point support.
//
// Limits: the footprint is the mesh's vertices (the renderer's subdivided mesh: one every
// centimetre or less), not the exact contact area; the table between them is not checked.
#include <functional>
#include <vector>

#include "core/mesh.hpp"
#include "core/pose.hpp"

namespace flowput::sim {

struct TableRestConfig {
  float footprint_band_m = 0.001f;  // metres above the lowest vertex that still count as footprint
  size_t max_points = 400;          // footprint points kept (evenly strided beyond that)
};

// The table top's height (metres, table frame z) at table point (x, y) (metres).
using TableHeight = std::function<float(float x_m, float y_m)>;

// The footprint of `mesh` (object frame, metres) resting with rotation `R_table_object`: its
// vertices whose table-frame height (R · v).z lies within footprint_band_m of the lowest one,
// object frame. Empty for an empty mesh.
std::vector<Eigen::Vector3f> footprint(const TriangleMesh& mesh, const Eigen::Matrix3f& R_table_object, const TableRestConfig& cfg = {});

// The table-frame correction T_adjust that takes an object whose footprint (object frame)
// rests on z = 0 at `T_table_base` onto the table top `height`: T_adjust · T_table_base rests on
// it (its footprint touches the top and is nowhere below it). A pose derived from the base (the
// object lifted or tilted by a hand above that spot) is placed as T_adjust · T_derived. The
// identity for an empty footprint.
Pose rest_on_table(const std::vector<Eigen::Vector3f>& footprint_object, const Pose& T_table_base, const TableHeight& height);

}  // namespace flowput::sim
