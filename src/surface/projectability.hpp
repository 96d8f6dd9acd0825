#pragma once
// The projectability map (§5.1): P = w_smooth·C + w_light·L + w_depth·D + w_user·U, clamped to
// 0 (very good for projection) … 255 (unusable), per table-map cell.
//   C  colour smoothness: the Sobel gradient magnitude of the colour (per channel, the largest
//      channel's), spread by a small max filter so that the gaps between printed text lines count
//      as text;
//   L  lightness: the inverted, normalised, thresholded grey level — 0 at and above
//      light_threshold × white, rising linearly to 255 at black;
//   D  physical surface: the Sobel gradient magnitude of the height map;
//   U  the user mask (0 … 255 per cell, added as given).
// Cells the camera did not see get P = unseen_cost.
//
// Unit conventions of the gradients (so that the parameters read as physical steps): the 3×3
// Sobel response divided by 4 equals the size of a step between two neighbouring cells
// (the kernel's weights 1 2 1 sum to 4). So C = color_gain × Δ for a colour step of Δ grey levels,
// and D = 255 × s / depth_step_full for a height step of s metres (before the optional blur).
//
// Pure function; deterministic.
#include <opencv2/core.hpp>

#include "surface/table_map.hpp"

namespace flowput::surface {

struct ProjectabilityConfig {
  float w_smooth = 1, w_light = 1, w_depth = 1, w_user = 1;  // weights of C, L, D, U (dimensionless)

  // C: colour smoothness
  float color_gain = 2.0f;      // C per grey level of step (a step of 128 levels saturates)
  float color_spread = 0.004f;  // metres: C is max-filtered over a square of this radius (0 = off);
                                //   ≥ half of a text line pitch (6 mm) closes the gaps between lines
  // L: lightness
  float light_threshold = 0.6f;  // 0..1 of the white level: at and above it L = 0
  float white_level = 0;         // grey level (0..255) taken as white; 0 = the white_percentile of
                                 //   the seen cells' grey levels (normalisation to the scene)
  float white_percentile = 0.98f;  // 0..1, used when white_level = 0
  float min_white_level = 64;      // grey level: the automatic white level is never taken below this
                                   //   (a dark scene is dark, not normalised to look light)
  // D: physical surface
  float depth_blur = 0.002f;       // metres: Gaussian sigma on the height map before Sobel (0 = off)
  float depth_step_full = 0.02f;   // metres: a height step of this size between neighbouring cells gives D = 255
  float depth_missing = 128;       // D (0..255) where the cell was seen but its height is unknown
  // P
  float unseen_cost = 255;         // P (0..255) of cells the camera did not see
};

struct ProjectabilityMap {
  TableGrid grid;
  cv::Mat1b P;                           // 0 very good … 255 unusable (§5.1)
  cv::Mat1b smooth, light, depth, user;  // the four parts C, L, D, U, each 0..255 before weighting
  float white_level = 0;                 // the grey level used as white for L (automatic or given)
};

// Throws InputError when the map is empty or its images' sizes differ from its grid, or the user
// mask is neither empty nor of the grid's size.
ProjectabilityMap compute_projectability(const TableMap& map, const cv::Mat1b& user_mask /* empty = none */,
                                         const ProjectabilityConfig& cfg = {});

// Validates a table map's shape against its grid (InputError naming `where` and the image).
void check_table_map(const TableMap& map, const char* where);

}  // namespace flowput::surface
