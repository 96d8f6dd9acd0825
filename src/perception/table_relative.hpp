#pragma once
// Points measured from the table under them instead of from the table plane.
//
// Preprocessing gives points in the plane's frame (preprocess.hpp): an object standing on a part of
// the table that lies a few millimetres under or over the plane (a sag, a board, the camera's
// fixed bias field, a drift the plane has not followed) has its points a few millimetres off the
// z = 0 its model stands on, and recognition's and tracking's millimetre scores see that offset.
// With the per-pixel table model (table_model.hpp: per pixel the table's height above the plane),
// each point's z less the table's height at its pixel is its height above the table under it: the
// frame in which an object's model stands at z = 0 wherever it is. The pipeline recognises and
// tracks in that frame and reports poses in the plane's (an object's pose raised by the table
// under it: table_height_under).
//
// Limits: the table under an object comes from the model at the object's own pixels (learned
// before it arrived or filled in from around it); a table step under an object is a step in its
// points. Pure functions; no state.
#include <span>
#include <vector>

#include "core/camera_model.hpp"
#include "core/pose.hpp"
#include "perception/preprocess.hpp"

namespace flowput::perception {

// z -= table_height[pixel] for every surviving point (above_points_table, by above_pixels) and
// the points of every cluster that is not a body (by pixels; its box recomputed). Bodies (clusters
// touching the border) stay in the plane's frame: touch detection measures fingertips there.
// `table_height`: one per pixel (TableModel::heights()); empty: nothing changes. Throws
// std::invalid_argument when a pixel index is outside it.
void points_above_table(PreprocessResult& pre, std::span<const float> table_height);

// The table's height above the plane (metres) under table-frame point `p_table`: the model at the
// pixel `p_table` projects to (nearest pixel centre); 0 outside the image, behind the camera, with
// an empty model or a non-finite value there.
float table_height_under(const Eigen::Vector3f& p_table, const CameraModel& camera, const Pose& T_camera_table,
                         std::span<const float> table_height);

}  // namespace flowput::perception
