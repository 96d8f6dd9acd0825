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
// The table under a pixel (TableUnder) is the model's height there less its standard error,
// towards the plane (a soft threshold): a height the model cannot tell from the plane is the
// plane. The standard error is the model's σ there over √learn_frames where the table was seen
// (the mean of the learning frames), and its σ itself where it was filled in (TableModelConfig::
// fill_sigma: under an object that stood there from the start, whose own lowest cells lift the
// fill-in by up to a millimetre or two on a flat table). So on a flat table the points stay above
// the plane (the model's noise, ≈ 0.1 mm, and the fill-in's bias move no object), and a sag, a
// warp, a board or a drift of millimetres moves them by all but that error.
//
// Limits: the table under an object comes from the model at the object's own pixels (learned
// before it arrived or filled in from around it); a table step under an object is a step in its
// points; departures from the plane smaller than the standard error are not followed (at 1 m on
// a Kinect v2, ≈ 0.4 mm where learned, 2 mm where filled in). Pure functions; no state.
#include <span>
#include <vector>

#include "core/camera_model.hpp"
#include "core/pose.hpp"
#include "perception/preprocess.hpp"
#include "perception/table_model.hpp"

namespace flowput::perception {

// The table's height above the plane under a pixel, as points are measured from it.
struct TableUnder {
  std::span<const float> heights;      // one per pixel (TableModel::heights()); empty: no model
  const TableModel* model = nullptr;   // its σ and learned flags; null: the heights as they are
  // Metres: heights[pixel] moved towards 0 by the model's standard error there (0 within it); 0
  // for a non-finite height. Throws std::invalid_argument when `pixel` is outside `heights`.
  float at(int pixel) const;
  bool empty() const { return heights.empty(); }
};

// The soft threshold: `h` moved towards 0 by `error` (≥ 0), 0 when |h| ≤ error.
float beyond_error(float h, float error);

// z -= table.at(pixel) for every surviving point (above_points_table, by above_pixels: bodies'
// too, so that a track's crop holds its object's points and the hand's in one frame) and the
// points of every cluster that is not a body (by pixels; its box recomputed). Bodies' clusters
// (touching the border) stay in the plane's frame: touch detection measures fingertips there.
// An empty `table`: nothing changes. Throws std::invalid_argument when a pixel index is outside it.
void points_above_table(PreprocessResult& pre, const TableUnder& table);

// The table's height above the plane (metres) under table-frame point `p_table`: table.at the
// pixel `p_table` projects to (nearest pixel centre); 0 outside the image, behind the camera or
// with an empty model.
float table_height_under(const Eigen::Vector3f& p_table, const CameraModel& camera, const Pose& T_camera_table, const TableUnder& table);

}  // namespace flowput::perception
