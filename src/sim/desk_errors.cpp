#include "sim/desk_errors.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "core/angles.hpp"
#include "core/depth_cloud.hpp"
#include "sim/random.hpp"

namespace flowput::sim {
namespace {

float smoothstep(float t) { return t * t * (3.0f - 2.0f * t); }

// A smooth random field of unit variance at (gx, gy) (grid cells from the first node): N(0, 1)
// values on an nx × ny grid, interpolated with smoothstep weights and divided by the root of the
// summed squared weights (an interpolation of independent normals has variance Σw², not 1).
float smooth_at(const std::vector<float>& nodes, int nx, int ny, float gx, float gy) {
  gx = std::clamp(gx, 0.0f, static_cast<float>(nx - 1) - 1e-4f);
  gy = std::clamp(gy, 0.0f, static_cast<float>(ny - 1) - 1e-4f);
  const int ix = static_cast<int>(gx), iy = static_cast<int>(gy);
  const float wx = smoothstep(gx - static_cast<float>(ix)), wy = smoothstep(gy - static_cast<float>(iy));
  auto node = [&](int x, int y) { return nodes[static_cast<size_t>(y) * nx + x]; };
  const float top = (1 - wx) * node(ix, iy) + wx * node(ix + 1, iy);
  const float bottom = (1 - wx) * node(ix, iy + 1) + wx * node(ix + 1, iy + 1);
  const float norm = std::sqrt(((1 - wx) * (1 - wx) + wx * wx) * ((1 - wy) * (1 - wy) + wy * wy));
  return ((1 - wy) * top + wy * bottom) / norm;
}

std::vector<float> gaussian_nodes(int nx, int ny, std::uint64_t seed) {
  SplitMix64 rng(seed);
  std::vector<float> nodes(static_cast<size_t>(nx) * ny);
  for (float& n : nodes) n = rng.gaussian();
  return nodes;
}

std::string size_text(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

}  // namespace

TableWarp::TableWarp(const DeskErrorConfig& cfg, float size_x_m, float size_y_m, std::uint64_t seed)
    : cfg_(cfg), size_x_(std::max(size_x_m, 1e-3f)), size_y_(std::max(size_y_m, 1e-3f)) {
  const float cell = std::max(cfg.warp_cell_m, 1e-3f);
  nx_ = static_cast<int>(std::ceil(size_x_ / cell)) + 2;
  ny_ = static_cast<int>(std::ceil(size_y_ / cell)) + 2;
  nodes_ = gaussian_nodes(nx_, ny_, mix_seed(seed, 11));
  SplitMix64 rng(mix_seed(seed, 12));
  const int boards = cfg.warp_board_width_m > 0 ? static_cast<int>(std::ceil(size_x_ / cfg.warp_board_width_m)) : 1;
  for (int b = 0; b < boards; ++b) boards_.push_back(rng.uniform(-1.0f, 1.0f) * cfg.warp_board_step_m);
}

float TableWarp::height(float x_m, float y_m) const {
  // Sag: zero at the edges, −warp_sag_m at the centre (clamped to the table).
  const float ex = std::clamp(2.0f * x_m / size_x_, -1.0f, 1.0f), ey = std::clamp(2.0f * y_m / size_y_, -1.0f, 1.0f);
  float h = -cfg_.warp_sag_m * (1 - ex * ex) * (1 - ey * ey);
  // Low-frequency part, grid anchored at the table's corner.
  const float cell = std::max(cfg_.warp_cell_m, 1e-3f);
  h += cfg_.warp_lowfreq_m * smooth_at(nodes_, nx_, ny_, (x_m + size_x_ / 2) / cell, (y_m + size_y_ / 2) / cell);
  // Boards side by side in x from the table's left edge.
  const int b = cfg_.warp_board_width_m > 0 ? static_cast<int>(std::floor((x_m + size_x_ / 2) / cfg_.warp_board_width_m)) : 0;
  h += boards_[static_cast<size_t>(std::clamp(b, 0, static_cast<int>(boards_.size()) - 1))];
  return h;
}

DeskDrift desk_drift(const DeskErrorConfig& cfg, double time_s) {
  DeskDrift d;
  const double t = std::max(0.0, static_cast<double>(cfg.drift_elapsed_s) + time_s);
  const double tau = std::max(static_cast<double>(cfg.drift_warmup_tau_s), 1e-6);
  d.offset_m = static_cast<float>(cfg.drift_warmup_m * (1.0 - std::exp(-t / tau)));
  const double angle = cfg.drift_tilt_deg_per_hour * kDegD * t / 3600.0;
  const double axis = cfg.drift_tilt_axis_deg * kDegD;
  d.omega_rad = Eigen::Vector2f(static_cast<float>(angle * std::cos(axis)), static_cast<float>(angle * std::sin(axis)));
  return d;
}

DeskErrors::DeskErrors(const DeskErrorConfig& cfg, const CameraModel& camera, const Pose& T_table_camera, float table_size_x_m,
                       float table_size_y_m, std::uint64_t seed)
    : cfg_(cfg), camera_(camera), T_table_camera_(T_table_camera), warp_(cfg, table_size_x_m, table_size_y_m, seed),
      rays_(pixel_rays(camera)) {
  const int w = camera.width, h = camera.height;
  const size_t n = static_cast<size_t>(w) * h;
  // 1. The unit's bias field: radial bowl plus a low-frequency field on a grid cell_px apart.
  bias_.assign(n, 0.0f);
  const float cell_px = std::max(cfg.bias_cell_frac, 1e-3f) * static_cast<float>(w);
  const int gx = static_cast<int>(std::ceil(static_cast<float>(w) / cell_px)) + 2;
  const int gy = static_cast<int>(std::ceil(static_cast<float>(h) / cell_px)) + 2;
  const std::vector<float> nodes = gaussian_nodes(gx, gy, mix_seed(seed, 7));
  const double rx = std::max(camera.cx, w - 1 - camera.cx), ry = std::max(camera.cy, h - 1 - camera.cy);
  const double inv_r2 = 1.0 / std::max(rx * rx + ry * ry, 1e-12);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double r2 = ((x - camera.cx) * (x - camera.cx) + (y - camera.cy) * (y - camera.cy)) * inv_r2;
      bias_[static_cast<size_t>(y) * w + x] = cfg.bias_radial_m * static_cast<float>(r2) +
                                              cfg.bias_lowfreq_m * smooth_at(nodes, gx, gy, static_cast<float>(x) / cell_px, static_cast<float>(y) / cell_px);
    }
  // 2. The warp's depth change where a pixel's ray meets the table: the point c + d·z (table
  // frame, d = R·ray) is at height d.z·z + c.z; at height h instead of 0, z changes by h / d.z,
  // with h taken where the ray meets the warped top (a few fixed-point steps from where it meets
  // z = 0: the warp's slope is about 1 %, so each step gains two orders of magnitude).
  warp_dz_.assign(n, 0.0f);
  const Eigen::Matrix3f R = T_table_camera.linear();
  const Eigen::Vector3f c = T_table_camera.translation();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f d = R * rays_[i];
    if (!(d.z() < -1e-6f)) continue;  // the ray never meets the table
    float top = 0;
    for (int it = 0; it < 3; ++it) {
      const Eigen::Vector3f p = c + d * ((top - c.z()) / d.z());
      top = warp_.height(p.x(), p.y());
    }
    warp_dz_[i] = top / d.z();
  }
}

void DeskErrors::apply(const DepthImage& clean, const Image<DeskSurface>& surface, const Image<float>& ir_reflectance, double time_s,
                       DepthImage& out) const {
  if (&out == &clean) throw std::invalid_argument("DeskErrors::apply: out must not be the clean image");
  out = clean;
  if (!cfg_.enabled || clean.empty()) return;
  const int w = camera_.width, h = camera_.height;
  if (clean.width != w || clean.height != h)
    throw std::invalid_argument("DeskErrors::apply: depth is " + size_text(clean.width, clean.height) + ", camera is " + size_text(w, h));
  if (surface.width != w || surface.height != h)
    throw std::invalid_argument("DeskErrors::apply: surface is " + size_text(surface.width, surface.height) + ", camera is " + size_text(w, h));
  if (!ir_reflectance.empty() && (ir_reflectance.width != w || ir_reflectance.height != h))
    throw std::invalid_argument("DeskErrors::apply: ir_reflectance is " + size_text(ir_reflectance.width, ir_reflectance.height) +
                                ", camera is " + size_text(w, h));

  const DeskDrift drift = desk_drift(cfg_, time_s);
  const float span = std::max(cfg_.material_bright - cfg_.material_dark, 1e-6f);
  for (size_t i = 0; i < out.data.size(); ++i) {
    const float z = clean.data[i];
    if (!(z > 0)) continue;
    const DeskSurface s = surface.data[i];
    float dz = bias_[i] + drift.offset_m + z * (drift.omega_rad.y() * rays_[i].x() - drift.omega_rad.x() * rays_[i].y());
    if (s == DeskSurface::kTable) dz += warp_dz_[i];
    if (!ir_reflectance.empty() && s != DeskSurface::kNone)
      dz += cfg_.material_offset_m * std::clamp((cfg_.material_bright - ir_reflectance.data[i]) / span, 0.0f, 1.0f);
    out.data[i] = z + dz;
  }
  if (cfg_.multipath_m != 0) add_multipath(clean, surface, out);
}

// 4. Multipath: a distance transform from the low standing pixels (the concave corners), over
// the table pixels near them; the standing pixels themselves by their height above the table.
void DeskErrors::add_multipath(const DepthImage& clean, const Image<DeskSurface>& surface, DepthImage& out) const {
  const int w = clean.width, h = clean.height;
  const Eigen::Matrix3f R = T_table_camera_.linear();
  const Eigen::Vector3f c = T_table_camera_.translation();
  const float decay = std::max(cfg_.multipath_decay_m, 1e-6f);
  cv::Mat not_corner(h, w, CV_8UC1, cv::Scalar(255));  // distanceTransform: distance to the nearest 0
  bool any = false;
  for (size_t i = 0; i < clean.data.size(); ++i) {
    if (surface.data[i] != DeskSurface::kStanding || !(clean.data[i] > 0)) continue;
    const Eigen::Vector3f p = c + R * (rays_[i] * clean.data[i]);
    const float height = p.z() - warp_.height(p.x(), p.y());  // above the (warped) table top under it
    if (height >= cfg_.multipath_wall_height_m) continue;
    not_corner.data[i] = 0;
    out.data[i] += cfg_.multipath_m * std::exp(-std::max(height, 0.0f) / decay);
    any = true;
  }
  if (!any) return;
  cv::Mat dist;
  cv::distanceTransform(not_corner, dist, cv::DIST_L2, cv::DIST_MASK_5);
  const float f = static_cast<float>(0.5 * (camera_.fx + camera_.fy));
  const float reach = 6.0f * decay;  // beyond this e^(−d/λ) < 0.25 %
  for (int y = 0; y < h; ++y) {
    const float* drow = dist.ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      const size_t i = static_cast<size_t>(y) * w + x;
      if (surface.data[i] != DeskSurface::kTable || !(clean.data[i] > 0)) continue;
      const float d_m = drow[x] * clean.data[i] / f;
      if (d_m > reach) continue;
      out.data[i] += cfg_.multipath_m * std::exp(-d_m / decay);
    }
  }
}

}  // namespace flowput::sim
