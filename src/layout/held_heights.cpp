#include "layout/held_heights.hpp"

#include <cmath>
#include <cstring>
#include <string>

#include "core/error.hpp"

namespace flowput::layout {

namespace {

float table_if_nan(float h) { return std::isfinite(h) ? h : 0.0f; }

bool same_map(const cv::Mat1f& a, const cv::Mat1f& b) {
  if (a.size() != b.size()) return false;
  for (int r = 0; r < a.rows; ++r)
    if (std::memcmp(a[r], b[r], sizeof(float) * static_cast<size_t>(a.cols)) != 0) return false;
  return true;
}

// Per cell: 1 when the measurement is above the held height by more than the band, 2 below, 0 within.
void classify(const cv::Mat1f& measured, const cv::Mat1f& held, const cv::Mat1f& sigma, const HeightHoldConfig& cfg, cv::Mat1b& beyond) {
  beyond.create(measured.size());
  for (int r = 0; r < measured.rows; ++r) {
    const float *m = measured[r], *h = held[r], *s = sigma[r];
    std::uint8_t* b = beyond[r];
    for (int c = 0; c < measured.cols; ++c) {
      const float d = table_if_nan(m[c]) - h[c];
      const float band = std::max(cfg.min_band, cfg.sigmas * s[c]);
      b[c] = d > band ? 1 : d < -band ? 2 : 0;
    }
  }
}

// Neighbours of (c, r) beyond the band in direction `dir` (the map's edge counts as not).
int support_of(const cv::Mat1b& beyond, int c, int r, std::uint8_t dir) {
  int n = 0;
  for (int y = std::max(0, r - 1); y <= std::min(beyond.rows - 1, r + 1); ++y) {
    const std::uint8_t* b = beyond[y];
    for (int x = std::max(0, c - 1); x <= std::min(beyond.cols - 1, c + 1); ++x) n += (x != c || y != r) && b[x] == dir;
  }
  return n;
}

}  // namespace

cv::Mat1f range_sigma(const surface::TableGrid& grid, const Eigen::Vector3f& camera, const std::function<float(float)>& sigma_at_range) {
  cv::Mat1f out(grid.rows, grid.cols);
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.cols; ++c) {
      const Eigen::Vector2f p = grid.centre(c, r);
      out(r, c) = sigma_at_range((camera - Eigen::Vector3f(p.x(), p.y(), 0.0f)).norm());
    }
  return out;
}

const cv::Mat1f& HeldHeights::update(const cv::Mat1f& measured, const cv::Mat1f& sigma) {
  if (measured.size() != sigma.size())
    throw InputError("held heights", "the σ map is " + std::to_string(sigma.rows) + " x " + std::to_string(sigma.cols) + ", the height map " +
                                         std::to_string(measured.rows) + " x " + std::to_string(measured.cols));
  stats_ = {};
  if (held_.size() != measured.size() || !same_map(sigma, sigma_)) {
    held_.create(measured.size());
    for (int r = 0; r < measured.rows; ++r)
      for (int c = 0; c < measured.cols; ++c) held_(r, c) = table_if_nan(measured(r, c));
    sigma.copyTo(sigma_);
    stats_.whole = true;
    stats_.changed = measured.rows * measured.cols;
    return held_;
  }
  classify(measured, held_, sigma_, cfg_, beyond_);
  for (int r = 0; r < measured.rows; ++r) {
    const std::uint8_t* b = beyond_[r];
    const float* m = measured[r];
    float* h = held_[r];
    for (int c = 0; c < measured.cols; ++c) {
      if (b[c] == 0 || support_of(beyond_, c, r, b[c]) < cfg_.support) continue;
      const float now = table_if_nan(m[c]);
      stats_.changed += 1;
      stats_.changed_tall += h[c] >= tall_ || now >= tall_;
      h[c] = now;
    }
  }
  return held_;
}

}  // namespace flowput::layout
