#include "perception/icp.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <vector>

namespace flowput::perception {

namespace {
Pose exp_se3(const Eigen::Matrix<double, 6, 1>& d) {
  const Eigen::Vector3d w = d.head<3>();
  const double angle = w.norm();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  if (angle > 1e-12) R = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
  Pose T = Pose::Identity();
  T.linear() = R.cast<float>();
  T.translation() = d.tail<3>().cast<float>();
  return T;
}
}  // namespace

IcpResult align_icp(const std::vector<Eigen::Vector3f>& scene, const ObjectModel& model, const Pose& T_init, const IcpConfig& cfg) {
  IcpResult res;
  Pose T = T_init;
  const PointSet& cloud = model.tracking();
  const bool prior = cfg.planar && cfg.use_prior && cfg.prior_yaw_sigma > 0 && cfg.prior_translation_sigma > 0;
  const double n2 = static_cast<double>(cfg.noise_sigma) * cfg.noise_sigma;
  const double w_yaw = prior ? n2 / (static_cast<double>(cfg.prior_yaw_sigma) * cfg.prior_yaw_sigma) : 0.0;
  const double w_t = prior ? n2 / (static_cast<double>(cfg.prior_translation_sigma) * cfg.prior_translation_sigma) : 0.0;
  for (size_t stage = 0; stage < cfg.cutoffs.size(); ++stage) {
    const float cutoff = cfg.cutoffs[stage];
    const bool robust = cfg.tukey_scale > 0 && stage + 1 == cfg.cutoffs.size();
    const double kernel = cfg.tukey_scale;
    bool converged = false;
    for (int it = 0; it < cfg.max_iterations_per_stage; ++it) {
      ++res.iterations;
      const Pose T_object_table = T.inverse();
      const Eigen::Matrix3f R = T.linear();
      // Normal equations of the linearised point-to-plane error with the update applied on the
      // left, in the table frame: q' = q + ω × q + v, residual (p − q')·n.
      Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
      int used = 0;
      for (const auto& p : scene) {
        const NearestResult nn = model.nearest_fast(T_object_table * p);
        if (nn.index < 0 || nn.distance > cutoff) continue;
        const Eigen::Vector3d q = (T * cloud.points[static_cast<size_t>(nn.index)]).cast<double>();
        const Eigen::Vector3d n = (R * cloud.normals[static_cast<size_t>(nn.index)]).cast<double>();
        const double r = (p.cast<double>() - q).dot(n);
        double w = 1;
        if (robust) {
          const double u = r / kernel;
          if (u * u >= 1) continue;
          w = (1 - u * u) * (1 - u * u);
        }
        Eigen::Matrix<double, 6, 1> J;
        J.head<3>() = q.cross(n);
        J.tail<3>() = n;
        A += w * J * J.transpose();
        b += w * J * r;
        ++used;
      }
      if (used < 6) break;
      if (cfg.planar) {
        // Keep ω_z, v_x, v_y (indices 2, 3, 4): fix the others to zero.
        for (int k : {0, 1, 5}) {
          A.row(k).setZero();
          A.col(k).setZero();
          A(k, k) = 1;
          b(k) = 0;
        }
        const Eigen::Matrix2d At = A.block<2, 2>(3, 3);
        const Eigen::Vector2d c = A.block<2, 1>(3, 2);
        res.yaw_information = static_cast<float>(A(2, 2) - c.dot(At.ldlt().solve(c)));
        if (prior) {
          // The update moves the object's origin o by ω_z ẑ × o + v and turns it by ω_z: rows
          // of the prior's residuals in (ω_z, v_x, v_y), weighted noise² / σ² (A is Σ J Jᵀ
          // without the 1 / noise² factor).
          const Eigen::Vector3d o = T.translation().cast<double>();
          const Eigen::Vector3d po = cfg.T_prior.translation().cast<double>();
          const double dyaw = std::atan2(static_cast<double>((cfg.T_prior.linear() * R.transpose())(1, 0)),
                                         static_cast<double>((cfg.T_prior.linear() * R.transpose())(0, 0)));
          A(2, 2) += w_yaw;
          b(2) += w_yaw * dyaw;
          Eigen::Matrix<double, 6, 1> jx = Eigen::Matrix<double, 6, 1>::Zero(), jy = jx;
          jx(2) = -o.y();
          jx(3) = 1;
          jy(2) = o.x();
          jy(4) = 1;
          A += w_t * (jx * jx.transpose() + jy * jy.transpose());
          b += w_t * (jx * (po.x() - o.x()) + jy * (po.y() - o.y()));
        }
      }
      const Eigen::Matrix<double, 6, 1> delta = A.ldlt().solve(b);
      if (!delta.allFinite()) break;
      T = exp_se3(delta) * T;
      if (delta.tail<3>().norm() < cfg.converged_translation && delta.head<3>().norm() < cfg.converged_rotation) {
        converged = true;
        break;
      }
    }
    res.converged = converged;
  }
  // Final inlier statistics at the last cut-off. nearest_fast: its grid reaches past the model's
  // bounds by more than the fine cut-off, and it ends at the nearest sample or one beside it
  // (2 mm apart), a k-d tree query's answer at a fraction of its cost.
  const float cutoff = cfg.cutoffs.empty() ? 0.025f : cfg.cutoffs.back();
  const Pose T_object_table = T.inverse();
  double sum2 = 0;
  thread_local std::vector<float> d2;
  d2.clear();
  for (const auto& p : scene) {
    const NearestResult nn = model.nearest_fast(T_object_table * p);
    if (nn.index >= 0 && nn.distance <= cutoff) {
      ++res.inliers;
      d2.push_back(nn.distance * nn.distance);
      sum2 += static_cast<double>(nn.distance) * nn.distance;
    }
  }
  res.T_table_object = T;
  res.inlier_rms = res.inliers ? static_cast<float>(std::sqrt(sum2 / res.inliers)) : 0.0f;
  if (!d2.empty()) {
    // The closest 90 %: the flying pixels the simulated (and real) ToF sensor leaves along depth
    // edges sit a few mm off every surface and dominate a plain RMS once most of an object is hidden.
    const size_t keep = std::max<size_t>(1, d2.size() * 9 / 10);
    std::nth_element(d2.begin(), d2.begin() + static_cast<std::ptrdiff_t>(keep - 1), d2.end());
    double s = 0;
    for (size_t i = 0; i < keep; ++i) s += d2[i];
    res.inlier_rms_trimmed = static_cast<float>(std::sqrt(s / static_cast<double>(keep)));
  }
  res.inlier_share = scene.empty() ? 0.0f : static_cast<float>(res.inliers) / static_cast<float>(scene.size());
  return res;
}

}  // namespace flowput::perception
