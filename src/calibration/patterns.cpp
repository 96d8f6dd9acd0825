#include "calibration/patterns.hpp"

#include <opencv2/core.hpp>
#include <opencv2/structured_light.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace flowput::calibration {

namespace {

ColorImage from_grey(const cv::Mat& m) {
  ColorImage img(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x) {
      const std::uint8_t g = m.at<std::uint8_t>(y, x);
      img.at(x, y) = {g, g, g};
    }
  return img;
}

cv::Mat to_grey(const ColorImage& img) {
  cv::Mat m(img.height, img.width, CV_8U);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) m.at<std::uint8_t>(y, x) = grey(img.at(x, y));
  return m;
}

int bits_for(int n) { return static_cast<int>(std::ceil(std::log2(static_cast<double>(n)))); }

cv::Ptr<cv::structured_light::GrayCodePattern> make_pattern(int width, int height, const PatternConfig& cfg) {
  cv::structured_light::GrayCodePattern::Params p;
  p.width = width;
  p.height = height;
  auto g = cv::structured_light::GrayCodePattern::create(p);
  g->setWhiteThreshold(static_cast<size_t>(cfg.white_threshold));
  g->setBlackThreshold(static_cast<size_t>(cfg.lit_threshold));
  return g;
}

float median_of(std::vector<std::uint8_t>& v) {
  if (v.empty()) return 0;
  auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// White and black grey images, the lit mask and its statistics.
void fill_contrast(const ColorImage& white, const ColorImage& black, const PatternConfig& cfg, DecodedImage& d) {
  d.width = white.width;
  d.height = white.height;
  d.u = Image<float>(d.width, d.height, std::numeric_limits<float>::quiet_NaN());
  d.v = d.u;
  d.white = Image<std::uint8_t>(d.width, d.height);
  d.black = d.white;
  std::vector<std::uint8_t> contrast, blacks;
  for (size_t i = 0; i < white.data.size(); ++i) {
    const std::uint8_t w = grey(white.data[i]), b = grey(black.data[i]);
    d.white.data[i] = w;
    d.black.data[i] = b;
    if (w - b > cfg.lit_threshold) {
      ++d.lit_pixels;
      d.saturated_pixels += w >= 250;
      contrast.push_back(static_cast<std::uint8_t>(w - b));
      blacks.push_back(b);
    }
  }
  d.median_contrast = median_of(contrast);
  d.median_black = median_of(blacks);
}

void check_input(const std::vector<ColorImage>& captured, size_t expected, const char* what) {
  if (captured.size() != expected)
    throw std::invalid_argument(std::string(what) + ": expected " + std::to_string(expected) + " captured frames, got " +
                                std::to_string(captured.size()));
  for (const auto& c : captured)
    if (c.width != captured[0].width || c.height != captured[0].height || c.empty())
      throw std::invalid_argument(std::string(what) + ": captured frames differ in size or are empty");
}

}  // namespace

int gray_code_frames(int width, int height) { return 2 * (bits_for(width) + bits_for(height)) + 2; }

std::vector<ColorImage> gray_code_sequence(int width, int height) {
  auto g = make_pattern(width, height, {});
  std::vector<cv::Mat> patterns;
  g->generate(patterns);
  cv::Mat black, white;
  g->getImagesForShadowMasks(black, white);
  std::vector<ColorImage> out;
  for (const auto& p : patterns) out.push_back(from_grey(p));
  out.push_back(from_grey(white));
  out.push_back(from_grey(black));
  return out;
}

std::vector<ColorImage> check_sequence(int width, int height, int check_bits) {
  std::vector<ColorImage> out;
  for (int axis = 0; axis < 2; ++axis)
    for (int b = 1; b <= check_bits; ++b) {
      ColorImage img(width, height);
      for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
          const int c = axis == 0 ? x : y;
          const std::uint8_t g = ((c >> b) & 1) ? 255 : 0;
          img.at(x, y) = {g, g, g};
        }
      out.push_back(std::move(img));
    }
  out.emplace_back(width, height, Rgb8{255, 255, 255});
  out.emplace_back(width, height, Rgb8{0, 0, 0});
  return out;
}

DecodedImage decode_gray_code(const std::vector<ColorImage>& captured, int proj_width, int proj_height,
                              const PatternConfig& cfg) {
  const size_t n = static_cast<size_t>(gray_code_frames(proj_width, proj_height));
  check_input(captured, n, "decode_gray_code");
  DecodedImage d;
  fill_contrast(captured[n - 2], captured[n - 1], cfg, d);
  std::vector<cv::Mat> grey_patterns;
  for (size_t k = 0; k + 2 < n; ++k) grey_patterns.push_back(to_grey(captured[k]));
  auto g = make_pattern(proj_width, proj_height, cfg);
  for (int y = 0; y < d.height; ++y)
    for (int x = 0; x < d.width; ++x) {
      if (d.white.at(x, y) - d.black.at(x, y) <= cfg.lit_threshold) continue;  // shadow or off the image
      cv::Point p;
      if (g->getProjPixel(grey_patterns, x, y, p)) continue;  // true = not decodable
      if (p.x < 0 || p.y < 0 || p.x >= proj_width || p.y >= proj_height) continue;
      d.u.at(x, y) = static_cast<float>(p.x);
      d.v.at(x, y) = static_cast<float>(p.y);
      ++d.decoded_pixels;
    }
  return d;
}

DecodedImage decode_check_sequence(const std::vector<ColorImage>& captured, int proj_width, int proj_height,
                                   const Image<float>& predicted_u, const Image<float>& predicted_v,
                                   const PatternConfig& cfg) {
  const int k = cfg.check_bits;
  const size_t n = static_cast<size_t>(2 * k + 2);
  check_input(captured, n, "decode_check_sequence");
  DecodedImage d;
  fill_contrast(captured[n - 2], captured[n - 1], cfg, d);
  if (predicted_u.width != d.width || predicted_u.height != d.height || predicted_v.width != d.width ||
      predicted_v.height != d.height)
    throw std::invalid_argument("decode_check_sequence: the prediction's size differs from the camera's");
  const int period = 1 << (k + 1);
  // The cell (2 projector pixels) of bits 1..k nearest to the prediction, as a pixel coordinate
  // at the cell's centre (the pixel p lit the camera means the true coordinate is in
  // [p - 0.5, p + 0.5); a cell of p ∈ {2j, 2j + 1} centres at 2j + 0.5).
  auto resolve = [&](int bits, float predicted, int size) -> float {
    const int cell_mod = bits << 1;  // x mod period, rounded down to even
    const float base = std::floor((predicted - cell_mod) / period) * period + cell_mod;
    float best = base;
    for (float c = base - period; c <= base + period; c += period)
      if (std::abs(c + 0.5f - predicted) < std::abs(best + 0.5f - predicted)) best = c;
    if (best < 0 || best >= size) return std::numeric_limits<float>::quiet_NaN();
    return best + 0.5f;
  };
  for (int y = 0; y < d.height; ++y)
    for (int x = 0; x < d.width; ++x) {
      const int w = d.white.at(x, y), b = d.black.at(x, y);
      if (w - b <= cfg.lit_threshold) continue;
      const float pu = predicted_u.at(x, y), pv = predicted_v.at(x, y);
      if (!(pu == pu) || !(pv == pv)) continue;
      const float mid = 0.5f * (w + b);
      int bx = 0, by = 0;
      bool ok = true;
      for (int i = 0; i < k && ok; ++i) {
        const float gx = grey(captured[static_cast<size_t>(i)].at(x, y));
        const float gy = grey(captured[static_cast<size_t>(k + i)].at(x, y));
        // Too close to the midpoint: that bit is not readable here.
        if (std::abs(gx - mid) * 2 < cfg.white_threshold || std::abs(gy - mid) * 2 < cfg.white_threshold) ok = false;
        bx |= (gx > mid) << i;
        by |= (gy > mid) << i;
      }
      if (!ok) continue;
      const float u = resolve(bx, pu, proj_width), v = resolve(by, pv, proj_height);
      if (!(u == u) || !(v == v)) continue;
      d.u.at(x, y) = u;
      d.v.at(x, y) = v;
      ++d.decoded_pixels;
    }
  return d;
}

}  // namespace flowput::calibration
