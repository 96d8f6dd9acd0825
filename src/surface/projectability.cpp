#include "surface/projectability.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <string>

#include "core/error.hpp"

namespace flowput::surface {
namespace {

std::string size_text(const cv::Mat& m) { return std::to_string(m.cols) + "x" + std::to_string(m.rows); }

std::uint8_t to_u8(float v) { return static_cast<std::uint8_t>(std::clamp(v + 0.5f, 0.0f, 255.0f)); }

}  // namespace

void check_table_map(const TableMap& map, const char* where) {
  const int cols = map.grid.cols, rows = map.grid.rows;
  if (cols <= 0 || rows <= 0) throw InputError(where, "the table map's grid is empty");
  auto check = [&](const cv::Mat& m, const char* name) {
    if (m.empty()) throw InputError(where, std::string("the table map's ") + name + " image is empty");
    if (m.cols != cols || m.rows != rows)
      throw InputError(where, std::string("the table map's ") + name + " image is " + size_text(m) + ", its grid " +
                                  std::to_string(cols) + "x" + std::to_string(rows));
  };
  check(map.color, "colour");
  check(map.ir, "IR");
  check(map.height, "height");
  check(map.seen, "seen");
}

ProjectabilityMap compute_projectability(const TableMap& map, const cv::Mat1b& user_mask, const ProjectabilityConfig& cfg) {
  check_table_map(map, "compute_projectability");
  const int cols = map.grid.cols, rows = map.grid.rows;
  if (!user_mask.empty() && (user_mask.cols != cols || user_mask.rows != rows))
    throw InputError("compute_projectability", "user mask is " + size_text(user_mask) + ", the grid " + std::to_string(cols) +
                                                   "x" + std::to_string(rows));
  ProjectabilityMap out;
  out.grid = map.grid;

  // C: Sobel per channel, the largest channel's magnitude.
  cv::Mat gx, gy;
  cv::Sobel(map.color, gx, CV_16S, 1, 0, 3, 1, 0, cv::BORDER_REPLICATE);
  cv::Sobel(map.color, gy, CV_16S, 0, 1, 3, 1, 0, cv::BORDER_REPLICATE);
  out.smooth.create(rows, cols);
  const float cgain = cfg.color_gain / 4.0f;
  for (int r = 0; r < rows; ++r) {
    const cv::Vec3s* xr = gx.ptr<cv::Vec3s>(r);
    const cv::Vec3s* yr = gy.ptr<cv::Vec3s>(r);
    std::uint8_t* o = out.smooth.ptr<std::uint8_t>(r);
    for (int c = 0; c < cols; ++c) {
      int best = 0;
      for (int k = 0; k < 3; ++k) best = std::max(best, xr[c][k] * xr[c][k] + yr[c][k] * yr[c][k]);
      o[c] = to_u8(cgain * std::sqrt(static_cast<float>(best)));
    }
  }
  const int spread = static_cast<int>(std::lround(cfg.color_spread / map.grid.cell));
  if (spread > 0)
    cv::dilate(out.smooth, out.smooth, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * spread + 1, 2 * spread + 1)),
               cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);

  // L: grey level, normalised to white, thresholded, inverted.
  cv::Mat1b grey(rows, cols);
  for (int r = 0; r < rows; ++r) {
    const cv::Vec3b* cr = map.color.ptr<cv::Vec3b>(r);
    std::uint8_t* g = grey.ptr<std::uint8_t>(r);
    for (int c = 0; c < cols; ++c) g[c] = to_u8(0.299f * cr[c][0] + 0.587f * cr[c][1] + 0.114f * cr[c][2]);
  }
  float white = cfg.white_level;
  if (!(white > 0)) {
    std::array<long, 256> hist{};
    long n = 0;
    for (int r = 0; r < rows; ++r) {
      const std::uint8_t* g = grey.ptr<std::uint8_t>(r);
      const std::uint8_t* s = map.seen.ptr<std::uint8_t>(r);
      for (int c = 0; c < cols; ++c)
        if (s[c]) ++hist[g[c]], ++n;
    }
    const long want = static_cast<long>(std::ceil(std::clamp(cfg.white_percentile, 0.0f, 1.0f) * static_cast<float>(n)));
    long acc = 0;
    int level = 255;
    for (int v = 0; v < 256 && n > 0; ++v) {
      acc += hist[static_cast<size_t>(v)];
      if (acc >= want) {
        level = v;
        break;
      }
    }
    white = std::max(static_cast<float>(level), cfg.min_white_level);
  }
  out.white_level = white;
  out.light.create(rows, cols);
  const float knee = std::max(1e-3f, cfg.light_threshold) * white;
  for (int r = 0; r < rows; ++r) {
    const std::uint8_t* g = grey.ptr<std::uint8_t>(r);
    std::uint8_t* o = out.light.ptr<std::uint8_t>(r);
    for (int c = 0; c < cols; ++c) o[c] = to_u8(255.0f * std::clamp(1.0f - g[c] / knee, 0.0f, 1.0f));
  }

  // D: Sobel of the height (unknown heights enter as the table level, and get depth_missing).
  cv::Mat1f h;
  map.height.copyTo(h);
  cv::patchNaNs(h, 0.0);
  if (cfg.depth_blur > 0) {
    const double sigma = cfg.depth_blur / map.grid.cell;
    cv::GaussianBlur(h, h, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
  }
  cv::Mat1f hx, hy;
  cv::Sobel(h, hx, CV_32F, 1, 0, 3, 1, 0, cv::BORDER_REPLICATE);
  cv::Sobel(h, hy, CV_32F, 0, 1, 3, 1, 0, cv::BORDER_REPLICATE);
  out.depth.create(rows, cols);
  const float dgain = 255.0f / (4.0f * std::max(1e-6f, cfg.depth_step_full));
  for (int r = 0; r < rows; ++r) {
    const float* xr = hx.ptr<float>(r);
    const float* yr = hy.ptr<float>(r);
    const float* hr = map.height.ptr<float>(r);
    std::uint8_t* o = out.depth.ptr<std::uint8_t>(r);
    for (int c = 0; c < cols; ++c)
      o[c] = hr[c] == hr[c] ? to_u8(dgain * std::sqrt(xr[c] * xr[c] + yr[c] * yr[c])) : to_u8(cfg.depth_missing);
  }

  // U and P.
  if (user_mask.empty())
    out.user = cv::Mat1b::zeros(rows, cols);
  else
    user_mask.copyTo(out.user);
  out.P.create(rows, cols);
  for (int r = 0; r < rows; ++r) {
    const std::uint8_t *C = out.smooth.ptr<std::uint8_t>(r), *L = out.light.ptr<std::uint8_t>(r),
                       *D = out.depth.ptr<std::uint8_t>(r), *U = out.user.ptr<std::uint8_t>(r),
                       *S = map.seen.ptr<std::uint8_t>(r);
    std::uint8_t* P = out.P.ptr<std::uint8_t>(r);
    for (int c = 0; c < cols; ++c)
      P[c] = S[c] ? to_u8(cfg.w_smooth * C[c] + cfg.w_light * L[c] + cfg.w_depth * D[c] + cfg.w_user * U[c])
                  : to_u8(cfg.unseen_cost);
  }
  return out;
}

}  // namespace flowput::surface
