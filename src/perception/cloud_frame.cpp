#include "perception/cloud_frame.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "perception/cloud_model.hpp"

namespace flowput::perception {

namespace {
bool usable(const Eigen::Vector3f& p, float max_depth) { return p.allFinite() && p.z() > 0 && (max_depth <= 0 || p.z() < max_depth); }

void finish(CloudFrame& f) {
  std::vector<float> z;
  for (const float d : f.depth.data)
    if (d > 0) z.push_back(d);
  f.valid = static_cast<int>(z.size());
  std::nth_element(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(z.size() / 2), z.end());
  f.median_depth = z[z.size() / 2];
  f.pixel_at_median_depth = static_cast<float>(f.median_depth / std::sqrt(f.camera.fx * f.camera.fy));
}
}  // namespace

CloudFrame frame_from_cloud(const PointSet& cloud, const CloudFrameConfig& cfg) {
  std::vector<Eigen::Vector3f> pts;
  for (const auto& p : cloud.points)
    if (usable(p, cfg.max_depth)) pts.push_back(p);
  if (pts.size() < 100)
    throw std::invalid_argument("frame_from_cloud: " + std::to_string(pts.size()) + " finite points in front of the camera, need 100");
  CloudFrame f;
  if (cloud.organized()) {
    // Least squares u = fx (x/z) + cx over the valid pixels (and v likewise).
    Eigen::Matrix2d Au = Eigen::Matrix2d::Zero(), Av = Eigen::Matrix2d::Zero();
    Eigen::Vector2d bu = Eigen::Vector2d::Zero(), bv = Eigen::Vector2d::Zero();
    for (int y = 0; y < cloud.height; ++y)
      for (int x = 0; x < cloud.width; ++x) {
        const Eigen::Vector3f& p = cloud.points[static_cast<size_t>(y) * cloud.width + x];
        if (!usable(p, cfg.max_depth)) continue;
        const Eigen::Vector2d a(p.x() / p.z(), 1), b(p.y() / p.z(), 1);
        Au += a * a.transpose(), bu += a * x;
        Av += b * b.transpose(), bv += b * y;
      }
    const Eigen::Vector2d ku = Au.ldlt().solve(bu), kv = Av.ldlt().solve(bv);
    f.camera.width = cloud.width;
    f.camera.height = cloud.height;
    f.camera.fx = ku[0], f.camera.cx = ku[1], f.camera.fy = kv[0], f.camera.cy = kv[1];
    f.depth = DepthImage(cloud.width, cloud.height, 0.0f);
    f.rays.resize(cloud.points.size());
    for (int y = 0; y < cloud.height; ++y)
      for (int x = 0; x < cloud.width; ++x) {
        const size_t i = static_cast<size_t>(y) * cloud.width + x;
        const Eigen::Vector3f& p = cloud.points[i];
        if (usable(p, cfg.max_depth)) {
          f.depth.data[i] = p.z();
          f.rays[i] = p / p.z();
        } else {
          f.rays[i] = f.camera.pixel_ray(x, y).cast<float>();
        }
      }
    finish(f);
    return f;
  }

  // Unorganised: a virtual camera whose pixel at the median depth is about the point spacing.
  std::vector<float> z;
  for (const auto& p : pts) z.push_back(p.z());
  std::nth_element(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(z.size() / 2), z.end());
  const float zmed = z[z.size() / 2];
  const float spacing = median_spacing(pts);
  if (!(spacing > 0)) throw std::invalid_argument("frame_from_cloud: the cloud's points coincide");
  double focal = zmed / (cfg.virtual_pixel_scale * spacing);
  float lo_x = 1e9f, hi_x = -1e9f, lo_y = 1e9f, hi_y = -1e9f;
  for (const auto& p : pts) {
    lo_x = std::min(lo_x, p.x() / p.z()), hi_x = std::max(hi_x, p.x() / p.z());
    lo_y = std::min(lo_y, p.y() / p.z()), hi_y = std::max(hi_y, p.y() / p.z());
  }
  const double span = std::max(hi_x - lo_x, hi_y - lo_y);
  focal = std::min(focal, (cfg.max_virtual_size - 8) / span);
  f.virtual_camera = true;
  f.camera.fx = f.camera.fy = focal;
  f.camera.width = static_cast<int>(std::ceil((hi_x - lo_x) * focal)) + 8;
  f.camera.height = static_cast<int>(std::ceil((hi_y - lo_y) * focal)) + 8;
  f.camera.cx = -lo_x * focal + 4;
  f.camera.cy = -lo_y * focal + 4;
  f.depth = DepthImage(f.camera.width, f.camera.height, 0.0f);
  f.rays.resize(f.depth.size());
  for (int y = 0; y < f.camera.height; ++y)
    for (int x = 0; x < f.camera.width; ++x) f.rays[static_cast<size_t>(y) * f.camera.width + x] = f.camera.pixel_ray(x, y).cast<float>();
  for (const auto& p : pts) {
    const int u = static_cast<int>(std::lround(f.camera.fx * p.x() / p.z() + f.camera.cx));
    const int v = static_cast<int>(std::lround(f.camera.fy * p.y() / p.z() + f.camera.cy));
    if (!f.depth.contains(u, v)) continue;
    const size_t i = static_cast<size_t>(v) * f.camera.width + u;
    if (f.depth.data[i] == 0 || p.z() < f.depth.data[i]) {
      f.depth.data[i] = p.z();
      f.rays[i] = p / p.z();  // the point itself, not the pixel centre
    }
  }
  finish(f);
  return f;
}

PointSet valid_points(const CloudFrame& frame) {
  PointSet s;
  for (size_t i = 0; i < frame.depth.size(); ++i)
    if (frame.depth.data[i] > 0) s.points.push_back(frame.rays[i] * frame.depth.data[i]);
  s.width = static_cast<int>(s.points.size());
  s.height = 1;
  return s;
}

}  // namespace flowput::perception
