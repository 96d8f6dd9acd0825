#pragma once
// The per-pixel table model (perception/table_model.hpp) from the live calibration's empty-table
// capture: the frames of the cleared table learned all at once, in the calibration's table frame,
// so that `flowput serve --table-model FILE` starts with a learned table on its first frame
// instead of learning it from the first frames it sees (with whatever stands on the table then).
//
// Thread safety: a pure function of its arguments.
#include <vector>

#include "calibration/calibration_file.hpp"
#include "perception/table_model.hpp"
#include "sensor/frame_source.hpp"

namespace flowput::calibration {

// Learns the model from `frames` (their depth, the camera of the first) starting from the table
// pose `T_table_camera` (the calibration's); the fit may refine that pose, which is returned in
// place. Throws InputError("empty-table capture", ...) when there are no frames, the frames'
// camera changes, or the model is not usable after them (its status message: depth mostly
// invalid, no table in view, too little of the image modelled).
perception::TableModel learn_empty_table(const std::vector<sensor::SensorFrame>& frames, Pose& T_table_camera,
                                         const perception::TableModelConfig& cfg = {});

}  // namespace flowput::calibration
