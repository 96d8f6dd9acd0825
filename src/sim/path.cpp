#include "sim/path.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/angles.hpp"

namespace flowput::sim {

Path::Path(std::vector<Eigen::Vector2f> waypoints, float speed, float start_time)
    : Path(waypoints, std::vector<float>(waypoints.size(), 0.0f), std::vector<float>(waypoints.size(), 0.0f), speed, start_time) {}

Path::Path(std::vector<Eigen::Vector2f> waypoints, std::vector<float> heights, std::vector<float> tilts, float speed, float start_time)
    : points_(std::move(waypoints)), heights_(std::move(heights)), tilts_(std::move(tilts)), speed_(speed), start_time_(start_time) {
  if (points_.size() < 2) throw std::invalid_argument("a path needs at least 2 waypoints");
  if (heights_.size() != points_.size() || tilts_.size() != points_.size())
    throw std::invalid_argument("a path needs one height and one tilt per waypoint");
  if (std::any_of(heights_.begin(), heights_.end(), [](float h) { return !(h >= 0); }))
    throw std::invalid_argument("a path's heights must be >= 0 (metres above the table)");
  if (!(speed > 0)) throw std::invalid_argument("a path's speed must be positive (m/s)");
  cumulative_.push_back(0);
  for (size_t i = 1; i < points_.size(); ++i) {
    const float dz = heights_[i] - heights_[i - 1];
    cumulative_.push_back(cumulative_.back() + std::sqrt((points_[i] - points_[i - 1]).squaredNorm() + dz * dz));
  }
  if (!(length() > 0)) throw std::invalid_argument("a path's waypoints must not all coincide");
}

PathState Path::at(float t) const {
  PathState s;
  const float d = std::clamp((t - start_time_) * speed_, 0.0f, length());
  s.distance = d;
  s.moving = t > start_time_ && t < end_time();
  // The segment containing d (skip zero-length segments for the heading).
  const auto it = std::upper_bound(cumulative_.begin(), cumulative_.end(), d);
  size_t i = static_cast<size_t>(std::max<std::ptrdiff_t>(1, it - cumulative_.begin()));
  i = std::min(i, points_.size() - 1);
  while (i + 1 < points_.size() && cumulative_[i] == cumulative_[i - 1]) ++i;
  const float seg = cumulative_[i] - cumulative_[i - 1];
  const float u = seg > 0 ? (d - cumulative_[i - 1]) / seg : 0;
  s.position = points_[i - 1] + u * (points_[i] - points_[i - 1]);
  s.height = heights_[i - 1] + u * (heights_[i] - heights_[i - 1]);
  s.tilt = tilts_[i - 1] + u * (tilts_[i] - tilts_[i - 1]);
  // Heading: this segment's direction across the table; a vertical one (a lift) takes the
  // nearest segment's before it, else after it.
  auto across = [&](size_t j) { return (points_[j] - points_[j - 1]).norm() > 0; };
  size_t j = i;
  while (j > 1 && !across(j)) --j;
  if (!across(j)) {
    j = i;
    while (j + 1 < points_.size() && !across(j)) ++j;
  }
  const Eigen::Vector2f dir = points_[j] - points_[j - 1];
  s.heading = std::atan2(dir.y(), dir.x());
  return s;
}

std::vector<Eigen::Vector2f> arc(const Eigen::Vector2f& centre, float radius, float a0, float a1, float step) {
  const int n = std::max(2, static_cast<int>(std::ceil(std::abs(a1 - a0) * radius / step)) + 1);
  std::vector<Eigen::Vector2f> pts;
  for (int k = 0; k < n; ++k) {
    const float a = a0 + (a1 - a0) * static_cast<float>(k) / static_cast<float>(n - 1);
    pts.emplace_back(centre + radius * Eigen::Vector2f(std::cos(a), std::sin(a)));
  }
  return pts;
}

std::vector<Eigen::Vector2f> paper_test_path() {
  // (1) a nearly straight part, 90 cm along +x; (2) a 180° turn of 10 cm radius (31.4 cm);
  // (3) back along a slightly sloped line that ends 20 cm lower; its length makes up 215 cm.
  constexpr float kTotal = 2.15f, kRadius = 0.10f, kStraight = 0.90f;
  const float turn = kPi * kRadius;
  const float sloped = kTotal - kStraight - turn;           // ≈ 0.936 m
  const float drop = 0.20f;
  const float run = std::sqrt(sloped * sloped - drop * drop);  // its extent along x
  const Eigen::Vector2f start(-kStraight / 2, 0.10f + kRadius);
  std::vector<Eigen::Vector2f> pts;
  pts.push_back(start);
  pts.emplace_back(start.x() + 0.45f, start.y() + 0.004f);  // "nearly" straight: a 4 mm bow
  const Eigen::Vector2f turn_in(start.x() + kStraight, start.y());
  // Exact length bookkeeping uses the straight chord; the bow adds < 0.1 mm.
  pts.push_back(turn_in);
  const Eigen::Vector2f centre(turn_in.x(), turn_in.y() - kRadius);
  auto a = arc(centre, kRadius, kPi / 2, -kPi / 2, 0.002f);
  pts.insert(pts.end(), a.begin() + 1, a.end());
  const Eigen::Vector2f turn_out = pts.back();
  pts.emplace_back(turn_out.x() - run, turn_out.y() - drop);
  return pts;
}

}  // namespace flowput::sim
