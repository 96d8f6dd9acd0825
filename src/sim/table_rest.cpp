#include "sim/table_rest.hpp"

#include <Eigen/Cholesky>

#include <algorithm>
#include <limits>

namespace flowput::sim {

std::vector<Eigen::Vector3f> footprint(const TriangleMesh& mesh, const Eigen::Matrix3f& R_table_object, const TableRestConfig& cfg) {
  float lowest = std::numeric_limits<float>::infinity();
  for (const auto& v : mesh.vertices) lowest = std::min(lowest, (R_table_object * v).z());
  std::vector<Eigen::Vector3f> all;
  for (const auto& v : mesh.vertices)
    if ((R_table_object * v).z() <= lowest + cfg.footprint_band_m) all.push_back(v);
  if (cfg.max_points == 0 || all.size() <= cfg.max_points) return all;
  std::vector<Eigen::Vector3f> kept;
  kept.reserve(cfg.max_points);
  for (size_t i = 0; i < cfg.max_points; ++i) kept.push_back(all[i * all.size() / cfg.max_points]);
  return kept;
}

Pose rest_on_table(const std::vector<Eigen::Vector3f>& footprint_object, const Pose& T_table_base, const TableHeight& height) {
  if (footprint_object.empty()) return Pose::Identity();
  std::vector<Eigen::Vector3f> p;
  p.reserve(footprint_object.size());
  Eigen::Vector3f centre = Eigen::Vector3f::Zero();
  for (const auto& f : footprint_object) {
    p.push_back(T_table_base * f);
    centre += p.back();
  }
  centre /= static_cast<float>(p.size());
  // The table under the footprint, relative to each footprint point: d = a + b·dx + c·dy. A small
  // ridge on the slopes keeps a footprint of one point or one line (a cylinder on its side) level
  // across it.
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  for (const auto& q : p) {
    const Eigen::Vector3d row(1.0, q.x() - centre.x(), q.y() - centre.y());
    const double d = height(q.x(), q.y()) - q.z();
    A += row * row.transpose();
    rhs += row * d;
  }
  A(1, 1) += 1e-6 * static_cast<double>(p.size());  // (1 mm)² per point: negligible beside a spread footprint
  A(2, 2) += 1e-6 * static_cast<double>(p.size());
  const Eigen::Vector3d coef = A.ldlt().solve(rhs);
  const Eigen::Vector3f normal = Eigen::Vector3f(static_cast<float>(-coef(1)), static_cast<float>(-coef(2)), 1.0f).normalized();
  const Eigen::Matrix3f R = Eigen::Quaternionf::FromTwoVectors(Eigen::Vector3f::UnitZ(), normal).toRotationMatrix();
  // Tilted about the footprint's centre, then raised until its highest contact touches.
  Pose T_tilt = Pose::Identity();
  T_tilt.linear() = R;
  T_tilt.translation() = centre - R * centre;
  float lift = -std::numeric_limits<float>::infinity();
  for (const auto& q0 : p) {
    const Eigen::Vector3f q = T_tilt * q0;
    lift = std::max(lift, height(q.x(), q.y()) - q.z());
  }
  Pose T_adjust = T_tilt;
  T_adjust.translation().z() += lift;
  return T_adjust;
}

}  // namespace flowput::sim
