#include "user_view.hpp"

#include <algorithm>
#include <cmath>

namespace flowput::bench {

namespace {

bool inside(const layout::RotatedRect& r, const Eigen::Vector2f& p) {
  const Eigen::Vector2f u(std::cos(r.alpha), std::sin(r.alpha)), v(-u.y(), u.x());
  const Eigen::Vector2f d = p - r.centre;
  return std::abs(d.dot(u)) <= r.half_w && std::abs(d.dot(v)) <= r.half_h;
}

// Distance between segments p0–p1 and q0–q1 (closest points by clamped parameters, sampled
// refinement not needed: the standard clamped solution).
float segment_distance(const Eigen::Vector3f& p0, const Eigen::Vector3f& p1, const Eigen::Vector3f& q0, const Eigen::Vector3f& q1) {
  const Eigen::Vector3f d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const float a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  float s = 0, t = 0;
  if (a <= 1e-12f && e <= 1e-12f) return r.norm();
  if (a <= 1e-12f) {
    t = std::clamp(f / e, 0.0f, 1.0f);
  } else {
    const float c = d1.dot(r);
    if (e <= 1e-12f) {
      s = std::clamp(-c / a, 0.0f, 1.0f);
    } else {
      const float b = d1.dot(d2), den = a * e - b * b;
      s = den > 1e-12f ? std::clamp((b * f - c * e) / den, 0.0f, 1.0f) : 0.0f;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0f, 1.0f);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0f, 1.0f);
      }
    }
  }
  return (p0 + d1 * s - (q0 + d2 * t)).norm();
}

}  // namespace

EyeCamera eye_camera(const Eigen::Vector3f& eye, const Eigen::Vector3f& target, int width, int height, double fov_x_deg) {
  EyeCamera e;
  e.camera = CameraModel::from_fov(width, height, fov_x_deg * M_PI / 180);
  e.T_table_eye = look_at(eye, target, -Eigen::Vector3f::UnitZ());
  e.table_xy.assign(static_cast<size_t>(width) * height, Eigen::Vector2f(1e9f, 1e9f));
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      const Eigen::Vector3f d = e.T_table_eye.linear() * e.camera.pixel_ray(u, v).cast<float>(), o = e.T_table_eye.translation();
      if (d.z() < 0) e.table_xy[static_cast<size_t>(v) * width + u] = (o + d * (-o.z() / d.z())).head<2>();
    }
  return e;
}

std::vector<Eigen::Vector2f> projector_table_xy(const sim::Simulator& sim) {
  const CameraModel& pc = sim.projector_camera();
  const Pose& T = sim.T_table_projector();
  std::vector<Eigen::Vector2f> xy(static_cast<size_t>(pc.width) * pc.height, Eigen::Vector2f(1e9f, 1e9f));
  for (int v = 0; v < pc.height; ++v)
    for (int u = 0; u < pc.width; ++u) {
      const Eigen::Vector3f d = T.linear() * pc.pixel_ray(u, v).cast<float>(), o = T.translation();
      if (d.z() < 0) xy[static_cast<size_t>(v) * pc.width + u] = (o + d * (-o.z() / d.z())).head<2>();
    }
  return xy;
}

ColorImage projector_image(const sim::Simulator& sim, const std::vector<Eigen::Vector2f>& projector_xy,
                           const std::vector<layout::RotatedRect>& rects) {
  const CameraModel& pc = sim.projector_camera();
  ColorImage img(pc.width, pc.height, Rgb8{0, 0, 0});
  for (size_t i = 0; i < projector_xy.size(); ++i)
    for (const layout::RotatedRect& r : rects)
      if (inside(r, projector_xy[i])) {
        img.data[i] = Rgb8{255, 255, 255};
        break;
      }
  return img;
}

std::vector<double> seen_in_view(const EyeCamera& eye, const ColorImage& on, const ColorImage& off,
                                 const std::vector<layout::RotatedRect>& rects, int threshold) {
  std::vector<double> lit(rects.size(), 0), all(rects.size(), 0);
  for (size_t i = 0; i < eye.table_xy.size(); ++i)
    for (size_t k = 0; k < rects.size(); ++k) {
      if (!inside(rects[k], eye.table_xy[i])) continue;
      ++all[k];
      const Rgb8 a = on.data[i], b = off.data[i];
      lit[k] += (a.r + a.g + a.b) - (b.r + b.g + b.b) > threshold;
      break;
    }
  std::vector<double> share(rects.size(), 0);
  for (size_t k = 0; k < rects.size(); ++k) share[k] = all[k] > 0 ? lit[k] / all[k] : 0;
  return share;
}

std::vector<int> pixels_in_view(const EyeCamera& eye, const std::vector<layout::RotatedRect>& rects) {
  std::vector<int> n(rects.size(), 0);
  for (const Eigen::Vector2f& q : eye.table_xy)
    for (size_t k = 0; k < rects.size(); ++k)
      if (inside(rects[k], q)) {
        ++n[k];
        break;
      }
  return n;
}

sim::HandPose touching_hand(const Eigen::Vector2f& touch, const layout::Viewer& viewer) {
  Eigen::Vector2f look = touch - viewer.eye.head<2>();
  if (look.squaredNorm() < 1e-12f) look = Eigen::Vector2f(0, 1);
  look.normalize();
  const Eigen::Vector2f right(look.y(), -look.x());
  const float side = viewer.hand == layout::Hand::right ? 1.0f : -1.0f;
  sim::HandPose h;
  const Eigen::Vector2f s = viewer.eye.head<2>() + side * 0.19f * right;
  h.shoulder = Eigen::Vector3f(s.x(), s.y(), viewer.eye.z() - 0.15f);
  const Eigen::Vector2f along = (touch - s).normalized();
  h.finger_dir = Eigen::Vector3f(along.x(), along.y(), -1.0f).normalized();
  h.fingertip = Eigen::Vector3f(touch.x(), touch.y(), 0.008f);
  return h;
}

double arm_cover_in_view(const sim::HandPose& hand, const Eigen::Vector3f& eye, const layout::RotatedRect& r) {
  const std::vector<sim::HandPart> parts = sim::hand_parts(hand);
  const auto c = r.corners();
  int covered = 0;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) {
      const Eigen::Vector2f q = c[0] + (i + 0.5f) / 10 * (c[1] - c[0]) + (j + 0.5f) / 10 * (c[3] - c[0]);
      const Eigen::Vector3f q3(q.x(), q.y(), 0.0f);
      bool hit = false;
      for (const sim::HandPart& p : parts) hit = hit || segment_distance(q3, eye, p.p0, p.p1) <= p.radius;
      covered += hit;
    }
  return covered / 100.0;
}

}  // namespace flowput::bench
