#pragma once
// Structured-light patterns for projector calibration and their decoding in a camera.
//
// The full sequence (for calibrating) is OpenCV's Gray code (cv::structured_light::GrayCodePattern):
// ceil(log2 width) column bits and ceil(log2 height) row bits, each as a pattern and its inverse,
// then an all-white and an all-black frame (for the shadow mask and the contrast). For
// 1280 × 800 that is 2 · (11 + 10) + 2 = 44 frames. The order is the order of
// `gray_code_sequence()`; a recording of it must keep that order (docs/CALIBRATION.md).
//
// The check sequence (for `calibrate --check`) is short: the binary bits 1..k of the column and
// the row (stripes 2 to 2^k pixels wide) and white and black, 2k + 2 frames (14 for k = 6). It
// tells a projector pixel only modulo 2^(k+1), within 2 pixels; the stored calibration's
// prediction resolves the rest (±2^k pixels), see decode_check_sequence().
//
// Decoded coordinates are projector pixels with the OpenCV convention (pixel centres at
// integers). Decoding is per camera pixel; sub-pixel refinement is in correspondences.hpp.
//
// Thread safety: pure functions.
#include <cstdint>
#include <vector>

#include "core/image.hpp"

namespace flowput::calibration {

struct PatternConfig {
  int white_threshold = 4;     // grey levels: a bit is decoded only when pattern and inverse differ
                               //   by more than this (≈ 3σ of the camera's noise on a grey average)
  int lit_threshold = 6;       // grey levels of white − black above which a pixel counts as lit
  int check_bits = 6;          // k of the check sequence (binary bits 1..k): tolerance ±2^k px
};

// The full Gray-code sequence for a projector of width × height (RGB, grey values).
std::vector<ColorImage> gray_code_sequence(int width, int height);
int gray_code_frames(int width, int height);  // its length

// The check sequence: bits 1..check_bits of x, then of y, then white, then black.
std::vector<ColorImage> check_sequence(int width, int height, int check_bits);

// Per camera pixel: the decoded projector pixel (integer, or the centre of a 2-pixel cell for
// the check sequence), and what the camera saw of white and black.
struct DecodedImage {
  int width = 0, height = 0;              // camera pixels
  Image<float> u, v;                      // projector pixel; NaN where not decoded
  Image<std::uint8_t> white, black;       // grey levels under the white and the black frame
  int lit_pixels = 0;                     // white − black > lit_threshold
  int decoded_pixels = 0;                 // decoded (a subset of lit)
  int saturated_pixels = 0;               // lit and white ≥ 250
  float median_contrast = 0;              // grey levels of white − black over the lit pixels
  float median_black = 0;                 // grey levels of black over the lit pixels

  bool decoded(int x, int y) const { return u.at(x, y) == u.at(x, y); }
};

// `captured`: the camera's images, one per frame of gray_code_sequence(), in order. Throws
// std::invalid_argument when the count or the sizes do not fit.
DecodedImage decode_gray_code(const std::vector<ColorImage>& captured, int proj_width, int proj_height,
                              const PatternConfig& cfg = {});

// `predicted_u/v`: the stored calibration's projector pixel per camera pixel (NaN = none). A
// pixel decodes to the cell consistent with its bits nearest the prediction.
DecodedImage decode_check_sequence(const std::vector<ColorImage>& captured, int proj_width, int proj_height,
                                   const Image<float>& predicted_u, const Image<float>& predicted_v,
                                   const PatternConfig& cfg = {});

// Grey level of an RGB pixel (the mean of the channels: the patterns are white light).
inline std::uint8_t grey(const Rgb8& c) { return static_cast<std::uint8_t>((c.r + c.g + c.b + 1) / 3); }

}  // namespace flowput::calibration
