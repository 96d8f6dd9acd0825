#include "calibration/projector_solver.hpp"

#include <Eigen/Dense>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include <algorithm>
#include <array>
#include <cmath>

namespace flowput::calibration {

std::optional<Eigen::Vector2d> project_to_projector(const CameraModel& projector, const Pose& T_camera_projector,
                                                    const Eigen::Vector3d& p_camera) {
  const Eigen::Vector3d q = T_camera_projector.cast<double>().inverse() * p_camera;
  return projector.project(q);
}

namespace {

// Normalised DLT (Hartley & Zisserman, Alg. 7.1): P with x ~ P X, then K, R, t from it.
bool dlt(const std::vector<cv::Point3f>& X, const std::vector<cv::Point2f>& x, cv::Mat& K, Pose& T_projector_camera,
         std::string& why) {
  const size_t n = X.size();
  Eigen::Vector3d c3 = Eigen::Vector3d::Zero();
  Eigen::Vector2d c2 = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < n; ++i) c3 += Eigen::Vector3d(X[i].x, X[i].y, X[i].z), c2 += Eigen::Vector2d(x[i].x, x[i].y);
  c3 /= n, c2 /= n;
  double s3 = 0, s2 = 0;
  for (size_t i = 0; i < n; ++i)
    s3 += (Eigen::Vector3d(X[i].x, X[i].y, X[i].z) - c3).norm(), s2 += (Eigen::Vector2d(x[i].x, x[i].y) - c2).norm();
  s3 = std::sqrt(3.0) * n / s3, s2 = std::sqrt(2.0) * n / s2;
  Eigen::Matrix<double, 12, 12> AtA = Eigen::Matrix<double, 12, 12>::Zero();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector4d P((X[i].x - c3.x()) * s3, (X[i].y - c3.y()) * s3, (X[i].z - c3.z()) * s3, 1);
    const double u = (x[i].x - c2.x()) * s2, v = (x[i].y - c2.y()) * s2;
    Eigen::Matrix<double, 12, 1> r1, r2;
    r1 << P, Eigen::Vector4d::Zero(), -u * P;
    r2 << Eigen::Vector4d::Zero(), P, -v * P;
    AtA += r1 * r1.transpose() + r2 * r2.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 12, 12>> es(AtA);
  const Eigen::Matrix<double, 12, 1> p = es.eigenvectors().col(0);
  Eigen::Matrix<double, 3, 4> Pn;
  Pn << p.segment<4>(0).transpose(), p.segment<4>(4).transpose(), p.segment<4>(8).transpose();
  Eigen::Matrix3d T2 = Eigen::Matrix3d::Identity();
  T2(0, 0) = T2(1, 1) = s2, T2(0, 2) = -s2 * c2.x(), T2(1, 2) = -s2 * c2.y();
  Eigen::Matrix4d T3 = Eigen::Matrix4d::Identity();
  T3.topLeftCorner<3, 3>() *= s3;
  T3.topRightCorner<3, 1>() = -s3 * c3;
  Eigen::Matrix<double, 3, 4> P = T2.inverse() * Pn * T3;
  // P = λ K [R | t] with det R = 1: det M > 0 makes λ > 0.
  if (P.leftCols<3>().determinant() < 0) P = -P;
  // M = K R by RQ decomposition of the left 3x3.
  cv::Mat Pcv(3, 4, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) Pcv.at<double>(r, c) = P(r, c);
  cv::Mat Kc, Rc, tc;
  cv::decomposeProjectionMatrix(Pcv, Kc, Rc, tc);
  Eigen::Matrix3d Ke, Re;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) Ke(r, c) = Kc.at<double>(r, c), Re(r, c) = Rc.at<double>(r, c);
  // Make K's diagonal positive (a sign flip of a column of K and the row of R).
  for (int k = 0; k < 3; ++k)
    if (Ke(k, k) < 0) Ke.col(k) *= -1, Re.row(k) *= -1;
  if (Re.determinant() < 0) {
    why = "the DLT found a reflection (the points may be nearly coplanar)";
    return false;
  }
  Ke /= Ke(2, 2);
  const Eigen::Vector3d C = Eigen::Vector3d(tc.at<double>(0), tc.at<double>(1), tc.at<double>(2)) / tc.at<double>(3);
  if (!(Ke(0, 0) > 0) || !(Ke(1, 1) > 0) || !std::isfinite(Ke(0, 0))) {
    why = "the DLT's focal length is not positive";
    return false;
  }
  K = cv::Mat::eye(3, 3, CV_64F);
  K.at<double>(0, 0) = Ke(0, 0), K.at<double>(1, 1) = Ke(1, 1);
  K.at<double>(0, 2) = Ke(0, 2), K.at<double>(1, 2) = Ke(1, 2);  // skew dropped
  T_projector_camera = make_pose(Re.cast<float>(), (-Re * C).cast<float>());
  return true;
}


using Params = Eigen::Matrix<double, 12, 1>;

Eigen::Isometry3d pose_of(const Params& x) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d w = x.segment<3>(6);
  const double a = w.norm();
  T.linear() = a > 1e-15 ? Eigen::AngleAxisd(a, w / a).toRotationMatrix() : Eigen::Matrix3d::Identity();
  T.translation() = x.segment<3>(9);
  return T;
}

CameraModel model_of(const Params& x, int w, int h) {
  CameraModel m;
  m.width = w, m.height = h;
  m.fx = x(0), m.fy = x(1), m.cx = x(2), m.cy = x(3);
  m.distortion.k1 = x(4), m.distortion.k2 = x(5);
  return m;
}

// Pixel of camera-frame point X under parameters x (OpenCV's model with k1, k2 only).
Eigen::Vector2d project(const Params& x, const Eigen::Vector3d& X) {
  const Eigen::Vector3d q = pose_of(x) * X;
  const double a = q.x() / q.z(), b = q.y() / q.z(), r2 = a * a + b * b;
  const double f = 1 + x(4) * r2 + x(5) * r2 * r2;
  return {x(0) * a * f + x(2), x(1) * b * f + x(3)};
}

struct LmResult {
  Params x;
  Params sigma = Params::Zero();  // standard deviations from (JᵀJ)⁻¹ · σ²
};

// Levenberg–Marquardt on the squared reprojection error of the points `idx`, with a numeric
// (central-difference) Jacobian: 12 parameters, so the normal equations are 12 × 12 whatever
// the number of points.
LmResult levenberg_marquardt(const std::vector<Correspondence>& pts, const std::vector<size_t>& idx, Params x,
                             const std::array<bool, 12>& free) {
  const int n_par = 12;
  auto cost = [&](const Params& p) {
    double c = 0;
    for (size_t i : idx) c += (project(p, pts[i].p_camera) - pts[i].projector_px).squaredNorm();
    return c;
  };
  double lambda = 1e-3, c = cost(x);
  Eigen::Matrix<double, 12, 12> JtJ;
  for (int it = 0; it < 50; ++it) {
    JtJ.setZero();
    Params Jtr = Params::Zero();
    Params h;
    for (int k = 0; k < n_par; ++k) h(k) = k < 4 ? 1e-3 : k < 6 ? 1e-6 : k < 9 ? 1e-7 : 1e-7;
    for (size_t i : idx) {
      const Eigen::Vector2d r = project(x, pts[i].p_camera) - pts[i].projector_px;
      Eigen::Matrix<double, 2, 12> J;
      for (int k = 0; k < n_par; ++k) {
        if (!free[static_cast<size_t>(k)]) {
          J.col(k).setZero();
          continue;
        }
        Params xp = x, xm = x;
        xp(k) += h(k), xm(k) -= h(k);
        J.col(k) = (project(xp, pts[i].p_camera) - project(xm, pts[i].p_camera)) / (2 * h(k));
      }
      JtJ += J.transpose() * J;
      Jtr += J.transpose() * r;
    }
    for (int k = 0; k < n_par; ++k)
      if (!free[static_cast<size_t>(k)]) JtJ(k, k) = 1;
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Eigen::Matrix<double, 12, 12> A = JtJ;
      A.diagonal() *= 1 + lambda;
      const Params dx = -A.ldlt().solve(Jtr);
      const Params xn = x + dx;
      const double cn = cost(xn);
      if (cn < c) {
        const double rel = (c - cn) / c;
        x = xn, c = cn, lambda = std::max(lambda / 10, 1e-9), improved = true;
        if (rel < 1e-10) it = 1000;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
  }
  LmResult r;
  r.x = x;
  const double s2 = c / std::max<double>(1, 2.0 * idx.size() - n_par);
  const Eigen::Matrix<double, 12, 12> cov = JtJ.inverse() * s2;
  for (int k = 0; k < n_par; ++k) r.sigma(k) = std::sqrt(std::max(0.0, cov(k, k)));
  return r;
}

}  // namespace

ProjectorSolution solve_projector(const std::vector<Correspondence>& points, int proj_width, int proj_height,
                                  const SolverConfig& cfg) {
  ProjectorSolution sol;
  sol.residual_px.assign(points.size(), std::nan(""));
  sol.inlier.assign(points.size(), false);
  if (points.size() < 50) {
    sol.reason = "only " + std::to_string(points.size()) + " correspondences (need at least 50)";
    return sol;
  }
  // Evenly subsampled indices.
  std::vector<size_t> use;
  const size_t n_use = std::min(points.size(), static_cast<size_t>(std::max(cfg.max_points, 50)));
  for (size_t k = 0; k < n_use; ++k) use.push_back(k * points.size() / n_use);
  std::vector<bool> active(use.size(), true);

  cv::Mat K;
  Pose T_init;
  {
    std::vector<cv::Point3f> X;
    std::vector<cv::Point2f> x;
    for (size_t i : use)
      X.emplace_back(points[i].p_camera.x(), points[i].p_camera.y(), points[i].p_camera.z()),
          x.emplace_back(points[i].projector_px.x(), points[i].projector_px.y());
    if (!dlt(X, x, K, T_init, sol.reason)) return sol;
  }
  // Parameters: fx fy cx cy k1 k2 | rotation vector (3) | translation (3), T_projector_camera.
  Params x0;
  x0 << K.at<double>(0, 0), K.at<double>(1, 1), K.at<double>(0, 2), K.at<double>(1, 2), 0, 0, 0, 0, 0, 0, 0, 0;
  {
    const Eigen::AngleAxisd aa(T_init.linear().cast<double>());
    x0.segment<3>(6) = aa.axis() * aa.angle();
    x0.segment<3>(9) = T_init.translation().cast<double>();
  }
  std::vector<double> weight(use.size(), 1.0);
  for (int round = 0; round <= cfg.robust_rounds; ++round) {
    std::vector<size_t> act;
    for (size_t k = 0; k < use.size(); ++k)
      if (active[k]) act.push_back(use[k]);
    if (act.size() < 50) {
      sol.reason = "too few inliers left after removing outliers";
      return sol;
    }
    std::array<bool, 12> free;
    free.fill(true);
    free[4] = free[5] = cfg.solve_radial;
    const LmResult lm = levenberg_marquardt(points, act, x0, free);
    x0 = lm.x;
    sol.fx_sigma_px = lm.sigma(0);
    sol.cx_sigma_px = lm.sigma(2);
    sol.cy_sigma_px = lm.sigma(3);
    sol.projector = model_of(x0, proj_width, proj_height);
    sol.T_camera_projector = pose_of(x0).inverse().cast<float>();
    // Residuals of every used correspondence, and the next round's inliers.
    std::vector<double> res;
    for (size_t k = 0; k < use.size(); ++k) {
      const auto uv = project_to_projector(sol.projector, sol.T_camera_projector, points[use[k]].p_camera);
      const double e = uv ? (*uv - points[use[k]].projector_px).norm() : 1e9;
      sol.residual_px[use[k]] = e;
      if (active[k]) res.push_back(e);
    }
    std::nth_element(res.begin(), res.begin() + res.size() / 2, res.end());
    const double thr = std::max(cfg.outlier_sigmas * 1.4826 * res[res.size() / 2], cfg.min_outlier_px);
    for (size_t k = 0; k < use.size(); ++k) active[k] = sol.residual_px[use[k]] <= thr;
  }
  double sq = 0;
  for (size_t k = 0; k < use.size(); ++k)
    if (active[k]) {
      sol.inlier[use[k]] = true;
      ++sol.inliers;
      sq += sol.residual_px[use[k]] * sol.residual_px[use[k]];
    }
  sol.rms_px = std::sqrt(sq / std::max(1, sol.inliers));
  sol.ok = true;
  return sol;
}

}  // namespace flowput::calibration

namespace flowput::calibration {

Pose solve_projector_pose(const std::vector<Correspondence>& points, const CameraModel& projector, const Pose& T_camera_projector_guess) {
  Params x;
  const Pose T = T_camera_projector_guess.inverse();
  const Eigen::AngleAxisd aa(T.linear().cast<double>());
  x << projector.fx, projector.fy, projector.cx, projector.cy, projector.distortion.k1, projector.distortion.k2, 0, 0, 0, 0, 0, 0;
  x.segment<3>(6) = aa.axis() * aa.angle();
  x.segment<3>(9) = T.translation().cast<double>();
  std::vector<size_t> idx(points.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = i;
  std::array<bool, 12> free;
  free.fill(false);
  for (size_t k = 6; k < 12; ++k) free[k] = true;
  // Two rounds: the second without the worst decodes (residual beyond 4 σ of the first).
  LmResult r = levenberg_marquardt(points, idx, x, free);
  std::vector<double> e;
  for (size_t i : idx) e.push_back((project(r.x, points[i].p_camera) - points[i].projector_px).norm());
  std::vector<double> sorted = e;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double thr = std::max(4 * 1.4826 * sorted[sorted.size() / 2], 1.0);
  std::vector<size_t> keep;
  for (size_t i = 0; i < e.size(); ++i)
    if (e[i] <= thr) keep.push_back(i);
  if (keep.size() >= 20) r = levenberg_marquardt(points, keep, r.x, free);
  return pose_of(r.x).inverse().cast<float>();
}

}  // namespace flowput::calibration
