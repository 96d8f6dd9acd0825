#pragma once
// The table map (§5.1, DESIGN.md "Units, frames, names"): colour, IR and height resampled from the
// depth camera into a top-down grid over the table frame (TableGrid, default 2 mm a cell).
//
// How a cell gets its values (TableMapper::build):
//   0. The table: the plane z = 0 of T_table_camera, or, given a per-pixel table model
//      (`table_height`: per depth pixel the table's own height above that plane, as
//      perception::TableModel::heights() gives for the same pose), the table as modelled. Every
//      height below is above the table at the pixel that measured it (the point's z less the
//      table's there), so a sagging or warped table, boards, the camera's fixed bias field and its
//      drift read as flat bare table, not as objects or as an unflat surface.
//   1. Ground look-up (precomputed once per camera and grid): the cell centre on the table plane
//      (z = 0) is projected into the depth camera, with distortion. If the depth pixel there sees a
//      point within ±ground_band of the table, the ray reached the table: the cell is bare table
//      and its height is that point's height above the table.
//   2. Elevated points: every depth pixel whose point lies between ground_band and max_height above
//      the table is splatted into the cell under it, keeping the highest (an object's top wins
//      over its sides). A cell left empty between splats (the camera's pixels are coarser than the
//      grid) takes the higher of two splats on opposite sides of it (along a row, column or
//      diagonal, within fill_radius cells), unless the ground look-up saw bare table there; the
//      rim of a splatted region is not grown.
//   3. Appearance: colour and IR are sampled bilinearly where the cell's surface point
//      (x, y, height) projects into the image — so a cell covered by an object shows the
//      object's top, not the table under it. For a bare-table cell (|height| within
//      ground_band) the pixel comes from a per-cell look-up table (cv::remap-style): the ground
//      point's pixel at z = 0 plus its derivative along the height (first order; the error is
//      below 0.01 px within the band), so the common case costs no projection; cells above the
//      band are projected exactly at their height.
//   A cell whose ground ray is blocked by something and that no splat reaches (the shadow behind
//   an object), or that sees something below the table (the floor past its edge), or that lies
//   outside the image, is not seen. A cell whose depth pixel has no measurement (0) but whose
//   colour is in the image is seen with unknown height (NaN): its colour is sampled at z = 0.
//
// The colour image must be registered to the depth camera (same intrinsics and size), as the
// simulator's and a Kinect's registered stream are. The IR image is optional (empty: ir is NaN).
//
// Thread safety: TableMapper keeps scratch buffers: one per thread. build_table_map is a pure
// function.
#include <opencv2/core.hpp>
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "core/pose.hpp"
#include "surface/table_grid.hpp"

namespace flowput::surface {

struct TableMapConfig {
  float max_height = 0.5f;     // metres above the table still resampled (higher: a lamp, a head)
  float ground_band = 0.008f;  // metres: |height| below this is the table surface itself; above it, an
                               //   object (≈ 6σ of the Kinect v2's noise at 0.95 m, 1.3 mm, with its
                               //   1 mm steps; a noisier or farther camera needs more, e.g. 0.02 for
                               //   a Kinect v1 at 1.5 m)
  int fill_radius = 2;         // cells: a hole between splats on both sides this far is filled
};

struct TableMap {
  TableGrid grid;
  cv::Mat3b color;   // rows × cols, channel order R, G, B (not OpenCV's BGR), 0 where not seen
  cv::Mat1f ir;      // IR intensity (the sensor's linear units), NaN where not seen or no IR given
  cv::Mat1f height;  // metres above the table (above the table model when one was given, else table
                     //   frame z), NaN where not seen or no depth
  cv::Mat1b seen;    // 255 where the camera saw this cell (colour valid), 0 elsewhere
};

// Precomputed per-cell and per-pixel look-ups for one camera, pose and grid; reuse it for every
// frame of a still camera.
class TableMapper {
 public:
  // Throws InputError when the camera model is unusable or the grid is empty.
  TableMapper(const TableGrid& grid, const CameraModel& camera, const Pose& T_table_camera, const TableMapConfig& cfg = {});

  const TableGrid& grid() const { return grid_; }
  const CameraModel& camera() const { return camera_; }
  const TableMapConfig& config() const { return cfg_; }

  // Throws InputError when depth or colour is empty or a size differs from the camera's
  // (the IR image may be empty), or when `table_height` is neither empty nor one value per depth
  // pixel. `table_height`: the per-pixel table model (see 0. above) for the pose this mapper was
  // made with; empty: heights above the plane. `out`'s buffers are reused when their size fits.
  void build(const DepthImage& depth, const ColorImage& color, const IrImage& ir, TableMap& out,
             std::span<const float> table_height = {});
  TableMap build(const DepthImage& depth, const ColorImage& color, const IrImage& ir, std::span<const float> table_height = {});

 private:
  TableGrid grid_;
  CameraModel camera_;
  TableMapConfig cfg_;
  Eigen::Vector3f centre_table_;         // camera centre, table frame
  Eigen::Vector3f up_camera_;            // table z axis in the camera frame
  std::vector<Eigen::Vector3f> ray_table_;   // per depth pixel: its ray (camera z = 1) in the table frame
  std::vector<Eigen::Vector3f> ground_camera_;  // per cell: the cell centre at z = 0, camera frame
  // Per cell, precomputed (the look-up table of the ground case):
  struct CellLookup {
    std::int32_t depth_pixel = -1;   // nearest depth pixel of the ground point, -1 = outside the image
    float u = -1, v = -1;            // the ground point's pixel (z = 0); u < 0: not in front of the camera
    float du = 0, dv = 0;            // d(u, v)/d(height), pixels per metre, at z = 0
    std::int32_t alt[3] = {-1, -1, -1};  // the other pixels of the 2x2 neighbourhood towards the ground point (dropouts)
  };
  std::vector<CellLookup> lookup_;
  cv::Mat1f splat_;                      // scratch: highest elevated point per cell
};

// The simple entry point: builds a TableMapper and uses it once.
TableMap build_table_map(const TableGrid& grid, const DepthImage& depth, const ColorImage& color, const IrImage& ir,
                         const CameraModel& camera, const Pose& T_table_camera, const TableMapConfig& cfg = {},
                         std::span<const float> table_height = {});

}  // namespace flowput::surface
