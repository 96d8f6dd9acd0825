#pragma once
// A picture of a calibration's residuals over the projector image: each 32-pixel cell coloured
// by its median reprojection error (dark blue 0 → red at `full_scale_px`; grey: no points),
// and an arrow per cell from the observed to the predicted pixel, exaggerated `arrow_gain`
// times; a legend says the scale. What people look at to see where a calibration is poor
// (an edge the camera did not see, a region of mis-decodes, a radial pattern = lens distortion).
#include <filesystem>
#include <vector>

#include "calibration/calibrate.hpp"

namespace flowput::calibration {

struct ResidualPlotConfig {
  int cell_px = 32;            // projector pixels a side of a cell
  double full_scale_px = 1.0;  // projector px of error at the top of the colour scale
  double arrow_gain = 100;     // arrows are this many times the mean residual vector
  int image_width = 960;       // pixels of the picture (the projector image scaled to it)
};

// Writes a PNG (throws InputError when it cannot).
void write_residual_plot(const std::filesystem::path& file, const CalibrationResult& result, const ResidualPlotConfig& cfg = {});

}  // namespace flowput::calibration
