#include "render/projection.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace flowput::render {

Eigen::Matrix4f gl_projection(const CameraModel& cam, float near_m, float far_m) {
  if (!(near_m > 0 && far_m > near_m)) throw std::invalid_argument("gl_projection: need 0 < near < far");
  const double W = cam.width, H = cam.height;
  Eigen::Matrix4d P = Eigen::Matrix4d::Zero();
  // clip = P * (X, Y, Z, 1) with clip w = Z: x_ndc = (2 fx X / Z + 2 (cx + 0.5)) / W − 1.
  P(0, 0) = 2 * cam.fx / W;
  P(0, 2) = 2 * (cam.cx + 0.5) / W - 1;
  P(1, 1) = 2 * cam.fy / H;
  P(1, 2) = 2 * (cam.cy + 0.5) / H - 1;
  P(2, 2) = (far_m + near_m) / static_cast<double>(far_m - near_m);
  P(2, 3) = -2.0 * far_m * near_m / (far_m - near_m);
  P(3, 2) = 1;
  return P.cast<float>();
}

CameraModel undistorted_view(const CameraModel& cam, float supersample, int margin_px) {
  if (cam.distortion.is_zero() && supersample == 1.0f) return cam;
  // The undistorted normalised coordinates of the image's outer edge (pixel edges at -0.5 and
  // W - 0.5): with barrel or pincushion distortion the extremes are on the border.
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  auto extend = [&](double u, double v) {
    const Eigen::Vector2d n = cam.undistort_pixel({u, v});
    x0 = std::min(x0, n.x()), x1 = std::max(x1, n.x());
    y0 = std::min(y0, n.y()), y1 = std::max(y1, n.y());
  };
  const double W = cam.width - 0.5, H = cam.height - 0.5;
  for (int u = 0; u <= cam.width; ++u) extend(u - 0.5, -0.5), extend(u - 0.5, H);
  for (int v = 0; v <= cam.height; ++v) extend(-0.5, v - 0.5), extend(W, v - 0.5);
  CameraModel p;
  p.fx = cam.fx * supersample;
  p.fy = cam.fy * supersample;
  p.cx = margin_px - p.fx * x0;
  p.cy = margin_px - p.fy * y0;
  p.width = static_cast<int>(std::ceil(p.fx * (x1 - x0) + 2 * margin_px));
  p.height = static_cast<int>(std::ceil(p.fy * (y1 - y0) + 2 * margin_px));
  return p;
}

std::vector<float> distortion_map(const CameraModel& cam, const CameraModel& pinhole) {
  std::vector<float> map(static_cast<size_t>(cam.width) * cam.height * 2);
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u) {
      const Eigen::Vector2d n = cam.undistort_pixel({static_cast<double>(u), static_cast<double>(v)});
      const size_t i = (static_cast<size_t>(v) * cam.width + u) * 2;
      map[i] = static_cast<float>(pinhole.fx * n.x() + pinhole.cx);
      map[i + 1] = static_cast<float>(pinhole.fy * n.y() + pinhole.cy);
    }
  return map;
}

}  // namespace flowput::render
