#pragma once
// Whether frames come from the camera a calibration or a learned model was made for.

#include <string>

#include "core/camera_model.hpp"

namespace flowput {

// How `actual` (the frames' camera) differs from `expected` (the one a calibration or a learned
// model was made for), as "a 640x480 camera, the frames are 512x424"; empty when it is the same
// camera: the same size and focal lengths within 5 % (a calibration refines the factory's
// intrinsics by far less than that; another camera or depth mode differs by more).
std::string camera_difference(const CameraModel& expected, const CameraModel& actual);

}  // namespace flowput
