#pragma once
// How much of an IR image is saturated, whatever the camera's bit depth: a clipped sensor holds
// its brightest pixels at its ceiling (1023 on a PS1080's 10-bit IR, 255 in GRAY8, 65535 on a
// Kinect v2), so the ceiling is the image's largest value when many pixels sit on it. An image
// whose largest value belongs to a few pixels is the tail of an unclipped image: none saturated.
#include "core/image.hpp"

namespace flowput::sensor {

struct IrSaturationConfig {
  // Share of the image's pixels (0..1) that must hold its largest value for that value to be
  // taken as the sensor's ceiling. An unclipped 512×424 IR image has its maximum in a handful of
  // pixels (≈ 1e-5); 0.2 % is well above that and below the 1 % doctor warns at.
  float min_pile = 0.002f;
};

// The share (0..1) of the image's pixels at the sensor's ceiling; 0 for an empty image, an image
// of zeros (no return at all), or one without a pile at its largest value.
float ir_saturation(const IrImage& ir, const IrSaturationConfig& cfg = {});

}  // namespace flowput::sensor
