#include "render/prediction.hpp"

#include <cmath>
#include <stdexcept>

#include "core/angles.hpp"

namespace flowput::render {

Pose predict_pose(const Pose& T, const Eigen::Vector3f& velocity, float yaw_rate, double dt_s) {
  const float dt = static_cast<float>(dt_s);
  Pose out = T;
  out.linear() = Eigen::AngleAxisf(yaw_rate * dt, Eigen::Vector3f::UnitZ()).toRotationMatrix() * T.linear();
  out.translation() = T.translation() + velocity * dt;
  return out;
}

void MotionEstimator::add(const Pose& T, double time_s) {
  if (!history_.empty() && time_s <= history_.back().t)
    throw std::invalid_argument("MotionEstimator::add: times must increase");
  if (!history_.empty() && time_s - history_.back().t > cfg_.max_gap_s) history_.clear();
  double yaw = yaw_of(T);
  if (!history_.empty()) {
    // Unwrap against the previous yaw, so a turn through ±π is a small step.
    const double prev = history_.back().yaw;
    yaw = prev + std::remainder(yaw - prev, 2 * kPiD);
  }
  history_.push_back({time_s, T.translation(), yaw, T});
  while (history_.size() > 1 && time_s - history_.front().t > cfg_.window_s + 1e-9) history_.pop_front();
}

Motion MotionEstimator::motion() const {
  Motion m;
  const int n = static_cast<int>(history_.size());
  if (n < cfg_.min_samples || n < 2) return m;
  // Least-squares slope of position and yaw against time (times centred for conditioning).
  double tm = 0;
  for (const auto& s : history_) tm += s.t;
  tm /= n;
  double stt = 0, yaw_m = 0;
  Eigen::Vector3d pm = Eigen::Vector3d::Zero();
  for (const auto& s : history_) pm += s.p.cast<double>(), yaw_m += s.yaw;
  pm /= n;
  yaw_m /= n;
  Eigen::Vector3d stp = Eigen::Vector3d::Zero();
  double sty = 0;
  for (const auto& s : history_) {
    const double dt = s.t - tm;
    stt += dt * dt;
    stp += dt * (s.p.cast<double>() - pm);
    sty += dt * (s.yaw - yaw_m);
  }
  if (stt <= 0) return m;
  m.velocity = (stp / stt).cast<float>();
  m.yaw_rate = static_cast<float>(sty / stt);
  m.samples = n;
  const double t_last = history_.back().t;
  m.position = (pm + (stp / stt) * (t_last - tm)).cast<float>();
  m.yaw = yaw_m + (sty / stt) * (t_last - tm);
  return m;
}

Pose MotionEstimator::predict(double display_time_s) const {
  if (history_.empty()) throw std::logic_error("MotionEstimator::predict: no pose yet");
  const Sample& last = history_.back();
  const Motion m = motion();
  if (m.samples == 0) return last.T;
  // The last pose's tilt kept, its yaw and position replaced by the fitted ones.
  Pose fitted = last.T;
  fitted.linear() = Eigen::AngleAxisf(static_cast<float>(m.yaw - last.yaw), Eigen::Vector3f::UnitZ()).toRotationMatrix() * last.T.linear();
  fitted.translation() = m.position;
  return predict_pose(fitted, m.velocity, m.yaw_rate, display_time_s - last.t);
}

}  // namespace flowput::render
