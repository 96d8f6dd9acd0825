#include "perception/point_to_plane.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>

namespace flowput::perception {

Matrix6d PointToPlaneSystem::information() const {
  Matrix6d A;
  int k = 0;
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) A(i, j) = A(j, i) = a_[k++];
  return A;
}

Vector6d PointToPlaneSystem::gradient() const { return Eigen::Map<const Vector6d>(b_); }

PointToPlaneStep solve_point_to_plane(const PointToPlaneSystem& system, const PointToPlaneConfig& cfg) {
  PointToPlaneStep step;
  const Matrix6d A = system.information();
  const Vector6d b = system.gradient();
  if (!A.allFinite() || !b.allFinite()) {
    step.finite = false;
    return step;
  }
  // y = Vᵀ b in the eigenbasis; each direction above the floor divided by its information.
  const Eigen::SelfAdjointEigenSolver<Matrix6d> es(A);
  const Vector6d& ev = es.eigenvalues();  // ascending
  Vector6d y = es.eigenvectors().transpose() * b;
  const double floor = std::max(0.0, cfg.degenerate_ratio * ev(5));
  for (int i = 0; i < 6; ++i) {
    if (ev(i) > floor) {
      y(i) /= ev(i);
      ++step.constrained;
    } else {
      y(i) = 0.0;
    }
  }
  step.delta = es.eigenvectors() * y;
  step.finite = step.delta.allFinite();
  return step;
}

Pose apply_point_to_plane_step(const Pose& T, const Vector6d& delta, const Eigen::Vector3f& pivot) {
  const Eigen::Vector3d w = delta.head<3>();
  const double angle = w.norm();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  if (angle > 1e-12) R = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
  const Eigen::Matrix3f Rf = R.cast<float>();
  Pose out = T;
  out.linear() = Rf * T.linear();
  out.translation() = Rf * (T.translation() - pivot) + pivot + delta.tail<3>().cast<float>();
  return out;
}

}  // namespace flowput::perception
