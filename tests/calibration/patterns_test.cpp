#include "calibration/patterns.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "calibration/correspondences.hpp"

namespace flowput::calibration {
namespace {

// A "camera" that sees the projector image 1:1 decodes every pixel to itself (an identity).
TEST(Patterns, GrayCodeDecodesItsOwnImagesExactly) {
  const int w = 100, h = 60;
  const auto seq = gray_code_sequence(w, h);
  ASSERT_EQ(static_cast<int>(seq.size()), gray_code_frames(w, h));
  EXPECT_EQ(gray_code_frames(1280, 800), 44);  // 2 · (11 + 10) + white + black
  const DecodedImage d = decode_gray_code(seq, w, h);
  EXPECT_EQ(d.decoded_pixels, w * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      ASSERT_EQ(d.u.at(x, y), x);
      ASSERT_EQ(d.v.at(x, y), y);
    }
}

TEST(Patterns, CheckSequenceResolvesAPredictionUpTo2PowK) {
  const int w = 300, h = 200, k = 6;
  const auto seq = check_sequence(w, h, k);
  ASSERT_EQ(seq.size(), static_cast<size_t>(2 * k + 2));
  // A prediction off by 40 px (< 2^6 = 64) still resolves to the true 2-px cell.
  Image<float> pu(w, h), pv(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) pu.at(x, y) = x + 40.0f, pv.at(x, y) = y - 40.0f;
  const DecodedImage d = decode_check_sequence(seq, w, h, pu, pv);
  int good = 0, decoded = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      if (!d.decoded(x, y)) continue;
      ++decoded;
      good += std::abs(d.u.at(x, y) - x) <= 0.5f && std::abs(d.v.at(x, y) - y) <= 0.5f;
    }
  // Cells resolved to a coordinate outside the image are dropped (near the borders).
  EXPECT_GT(decoded, w * h * 3 / 4);
  EXPECT_EQ(good, decoded);
}

TEST(Patterns, WrongFrameCountIsRejected) {
  auto seq = gray_code_sequence(64, 32);
  seq.pop_back();
  EXPECT_THROW(decode_gray_code(seq, 64, 32), std::invalid_argument);
}

// Quantised decodes (what a camera sampling a finer projector sees) refined by the local
// affine fit: against the exact map, the sub-pixel coordinate is far better than ±0.5 px.
TEST(Correspondences, LocalFitRemovesTheQuantisation) {
  const int w = 80, h = 60;
  CameraModel cam;
  cam.width = w, cam.height = h, cam.fx = cam.fy = 100, cam.cx = w / 2.0, cam.cy = h / 2.0;
  DecodedImage d;
  d.width = w, d.height = h;
  d.u = Image<float>(w, h), d.v = Image<float>(w, h);
  auto u_of = [](double x, double y) { return 2.7 * x + 0.31 * y + 10.2; };
  auto v_of = [](double x, double y) { return -0.2 * x + 2.55 * y + 5.7; };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) d.u.at(x, y) = std::round(u_of(x, y)), d.v.at(x, y) = std::round(v_of(x, y));
  const DepthImage depth(w, h, 1.0f);
  const auto pts = make_correspondences(d, depth, cam, 0);
  ASSERT_GT(pts.size(), 500u);
  double sq = 0;
  for (const auto& c : pts) {
    sq += std::pow(c.projector_px.x() - u_of(c.camera_px.x(), c.camera_px.y()), 2) +
          std::pow(c.projector_px.y() - v_of(c.camera_px.x(), c.camera_px.y()), 2);
    ASSERT_NEAR(c.p_camera.z(), 1.0, 1e-9);
  }
  // Rounding alone is sqrt(2/12) = 0.41 px RMS; 7×7 windows average it down ~7×.
  EXPECT_LT(std::sqrt(sq / pts.size()), 0.1);
}

}  // namespace
}  // namespace flowput::calibration
