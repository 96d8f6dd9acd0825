#include "perception/table_plane.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <sstream>

namespace flowput::perception {
namespace {

// splitmix64: small, seeded and the same on every platform (std::uniform_int_distribution is not).
struct Rng {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  size_t below(size_t n) { return static_cast<size_t>(next() % n); }
};

std::string percent(double share) {
  std::ostringstream s;
  s.precision(3);
  s << 100.0 * share << " %";
  return s.str();
}

// Least-squares plane (total least squares: the smallest principal axis) through the points
// that `use` selects; false when fewer than 3 or degenerate.
template <typename Select>
bool least_squares_plane(const std::vector<Eigen::Vector3f>& pts, Select use, Plane& out) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  size_t n = 0;
  for (const auto& p : pts)
    if (use(p)) {
      sum += p.cast<double>();
      ++n;
    }
  if (n < 3) return false;
  const Eigen::Vector3d mean = sum / static_cast<double>(n);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : pts)
    if (use(p)) {
      const Eigen::Vector3d q = p.cast<double>() - mean;
      cov.noalias() += q * q.transpose();
    }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  if (eig.info() != Eigen::Success || eig.eigenvalues()(1) <= 0) return false;  // collinear
  const Eigen::Vector3d normal = eig.eigenvectors().col(0);
  out.normal = normal.cast<float>();
  out.d = static_cast<float>(-normal.dot(mean));
  return true;
}

// Normal pointing to the camera (the origin): d = distance of the camera above the plane > 0.
Plane towards_camera(Plane pl) {
  if (pl.d < 0) {
    pl.normal = -pl.normal;
    pl.d = -pl.d;
  }
  return pl;
}

TablePlaneFit fit_points(const std::vector<Eigen::Vector3f>& pts, const TablePlaneConfig& cfg) {
  TablePlaneFit fit;
  if (pts.size() < static_cast<size_t>(std::max(cfg.min_points, 3))) {
    fit.reason = "only " + std::to_string(pts.size()) + " finite points (need " + std::to_string(cfg.min_points) + ")";
    return fit;
  }
  if (cfg.inlier_band <= 0 || cfg.ransac_iterations < 1) {
    fit.reason = "inlier_band and ransac_iterations must be positive";
    return fit;
  }

  // RANSAC, each hypothesis scored on the same fixed subsample (an even stride through the set).
  const size_t n_sample = std::min(pts.size(), static_cast<size_t>(std::max(cfg.ransac_sample_points, 3)));
  std::vector<Eigen::Vector3f> sample(n_sample);
  for (size_t i = 0; i < n_sample; ++i) sample[i] = pts[i * pts.size() / n_sample];

  Rng rng{cfg.seed};
  Plane best;
  size_t best_count = 0;
  for (int it = 0; it < cfg.ransac_iterations; ++it) {
    const Eigen::Vector3f& a = pts[rng.below(pts.size())];
    const Eigen::Vector3f& b = pts[rng.below(pts.size())];
    const Eigen::Vector3f& c = pts[rng.below(pts.size())];
    const Eigen::Vector3f n = (b - a).cross(c - a);
    const float len = n.norm();
    if (!(len > 1e-8f)) continue;  // repeated or collinear points
    Plane h;
    h.normal = n / len;
    h.d = -h.normal.dot(a);
    size_t count = 0;
    for (const auto& p : sample) count += std::abs(h.signed_distance(p)) < cfg.inlier_band;
    if (count > best_count) {
      best_count = count;
      best = h;
    }
  }
  if (best_count < 3) {
    fit.reason = "RANSAC found no plane (all samples degenerate)";
    return fit;
  }

  // Least squares on the inliers of the whole set, re-selecting them after each refit.
  Plane plane = best;
  for (int it = 0; it < std::max(cfg.refine_iterations, 1); ++it) {
    Plane refit;
    const Plane current = plane;
    if (!least_squares_plane(pts, [&](const Eigen::Vector3f& p) { return std::abs(current.signed_distance(p)) < cfg.inlier_band; }, refit))
      break;
    plane = refit;
  }
  plane = towards_camera(plane);

  double sq = 0;
  int inliers = 0;
  for (const auto& p : pts) {
    const float e = plane.signed_distance(p);
    if (std::abs(e) < cfg.inlier_band) {
      sq += static_cast<double>(e) * e;
      ++inliers;
    }
  }
  fit.plane_camera = plane;
  fit.T_camera_table = table_pose_from_plane(plane);
  fit.inliers = inliers;
  fit.inlier_share = static_cast<float>(inliers) / static_cast<float>(pts.size());
  fit.rms = inliers > 0 ? static_cast<float>(std::sqrt(sq / inliers)) : 0.0f;
  if (fit.inlier_share < cfg.min_inlier_share) {
    fit.reason = "the largest plane holds only " + percent(fit.inlier_share) + " of the finite points (need " +
                 percent(cfg.min_inlier_share) + ")";
    return fit;
  }
  fit.ok = true;
  return fit;
}

void append_finite(const PointSet& set, std::vector<Eigen::Vector3f>& out) {
  for (const auto& p : set.points)
    if (p.allFinite()) out.push_back(p);
}

}  // namespace

Pose table_pose_from_plane(const Plane& plane_camera) {
  const Plane pl = towards_camera(plane_camera);
  const Eigen::Vector3f z = pl.normal.normalized();
  // Where the optical axis (0, 0, t) meets the plane: n_z t + d = 0. A camera looking (almost)
  // along the table takes its perpendicular foot point instead.
  Eigen::Vector3f origin = -pl.d * z;
  if (z.z() < -1e-3f) origin = Eigen::Vector3f(0, 0, -pl.d / z.z());
  // x: the camera's x projected onto the plane; the camera's y when x is (nearly) the normal.
  Eigen::Vector3f x = Eigen::Vector3f::UnitX() - z.x() * z;
  if (x.norm() < 1e-3f) x = Eigen::Vector3f::UnitY() - z.y() * z;
  x.normalize();
  const Eigen::Vector3f y = z.cross(x);
  Eigen::Matrix3f R;
  R << x, y, z;
  return make_pose(R, origin);
}

TablePlaneFit fit_table_plane(const PointSet& points_camera, const TablePlaneConfig& cfg) {
  std::vector<Eigen::Vector3f> pts;
  pts.reserve(points_camera.size());
  append_finite(points_camera, pts);
  return fit_points(pts, cfg);
}

TablePlaneFit fit_table_plane(const std::vector<PointSet>& frames, const TablePlaneConfig& cfg) {
  std::vector<Eigen::Vector3f> pts;
  size_t total = 0;
  for (const auto& f : frames) total += f.size();
  pts.reserve(total);
  for (const auto& f : frames) append_finite(f, pts);
  TablePlaneFit fit = fit_points(pts, cfg);
  if (frames.empty()) fit.reason = "no frames";
  return fit;
}

PlaneCheck check_table_plane(const PointSet& points_camera, const TablePlaneFit& stored, const TablePlaneConfig& cfg) {
  PlaneCheck check;
  if (!stored.ok) {
    check.reason = "no stored plane to check against";
    return check;
  }
  const Pose T_table_camera = stored.T_camera_table.inverse();
  std::vector<Eigen::Vector3f> near;  // table frame
  size_t finite = 0, on_plane = 0;
  for (const auto& p : points_camera.points) {
    if (!p.allFinite()) continue;
    ++finite;
    const Eigen::Vector3f q = T_table_camera * p;
    if (std::abs(q.z()) < cfg.check_search_band) near.push_back(q);
    on_plane += std::abs(q.z()) < cfg.inlier_band;
  }
  if (finite < static_cast<size_t>(std::max(cfg.min_points, 3))) {
    check.reason = "only " + std::to_string(finite) + " finite points: cannot check the plane";
    return check;
  }
  check.inlier_share = static_cast<float>(on_plane) / static_cast<float>(finite);
  if (!near.empty()) {
    std::vector<float> z(near.size());
    for (size_t i = 0; i < near.size(); ++i) z[i] = near[i].z();
    std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
    check.median_offset_m = z[z.size() / 2];
  }
  // Local refit: all near points first, then the inliers of the refit (drops the lower parts of
  // objects that fell into the search band).
  Plane plane;
  if (!least_squares_plane(near, [](const Eigen::Vector3f&) { return true; }, plane)) {
    check.moved = true;
    check.reason = "the points near the stored plane do not span a plane";
    return check;
  }
  for (int it = 0; it < std::max(cfg.refine_iterations, 1); ++it) {
    Plane refit;
    const Plane current = plane;
    if (!least_squares_plane(near, [&](const Eigen::Vector3f& p) { return std::abs(current.signed_distance(p)) < cfg.inlier_band; }, refit))
      break;
    plane = refit;
  }
  if (plane.normal.z() < 0) {
    plane.normal = -plane.normal;
    plane.d = -plane.d;
  }
  check.tilt_deg = static_cast<float>(std::acos(std::clamp(plane.normal.z(), -1.0f, 1.0f)) * 180.0 / M_PI);
  check.offset_m = -plane.d / plane.normal.z();
  std::ostringstream why;
  if (check.inlier_share < cfg.min_check_inlier_share)
    why << "only " << percent(check.inlier_share) << " of the points lie on the stored plane; ";
  if (check.tilt_deg > cfg.max_tilt_deg) why << "the table tilted by " << check.tilt_deg << "° (limit " << cfg.max_tilt_deg << "°)";
  if (std::abs(check.offset_m) > cfg.max_offset_m) {
    if (check.tilt_deg > cfg.max_tilt_deg) why << "; ";
    why << "the table shifted by " << check.offset_m * 1000 << " mm (limit " << cfg.max_offset_m * 1000 << " mm)";
  }
  check.reason = why.str();
  if (check.reason.size() >= 2 && check.reason.ends_with("; ")) check.reason.resize(check.reason.size() - 2);
  check.moved = !check.reason.empty();
  return check;
}

TablePlaneFit refit_table_plane(const std::vector<Eigen::Vector3f>& points_camera, const Plane& guess, const TablePlaneConfig& cfg) {
  TablePlaneFit fit;
  Plane plane = guess;
  bool any = false;
  for (int it = 0; it < std::max(cfg.refine_iterations, 1); ++it) {
    Plane refit;
    const Plane current = plane;
    if (!least_squares_plane(points_camera, [&](const Eigen::Vector3f& p) { return std::abs(current.signed_distance(p)) < cfg.inlier_band; }, refit))
      break;
    plane = refit;
    any = true;
  }
  if (!any) {
    fit.reason = "fewer than 3 points (or only collinear ones) within " + std::to_string(cfg.inlier_band * 1000) + " mm of the plane";
    return fit;
  }
  plane = towards_camera(plane);
  double sq = 0;
  int inliers = 0;
  size_t finite = 0;
  for (const auto& p : points_camera) {
    if (!p.allFinite()) continue;
    ++finite;
    const float e = plane.signed_distance(p);
    if (std::abs(e) < cfg.inlier_band) sq += static_cast<double>(e) * e, ++inliers;
  }
  fit.plane_camera = plane;
  fit.T_camera_table = table_pose_from_plane(plane);
  fit.inliers = inliers;
  fit.inlier_share = finite > 0 ? static_cast<float>(inliers) / static_cast<float>(finite) : 0.0f;
  fit.rms = inliers > 0 ? static_cast<float>(std::sqrt(sq / inliers)) : 0.0f;
  if (inliers < cfg.min_points) {
    fit.reason = "only " + std::to_string(inliers) + " points on the plane (need " + std::to_string(cfg.min_points) + ")";
    return fit;
  }
  fit.ok = true;
  return fit;
}

Pose correct_table_pose(const Pose& T_camera_table, const Plane& plane_camera) {
  const Eigen::Vector3f z_old = T_camera_table.linear().col(2);
  Plane pl = plane_camera;
  if (pl.normal.dot(z_old) < 0) pl.normal = -pl.normal, pl.d = -pl.d;
  const Eigen::Vector3f n = pl.normal.normalized();
  const Eigen::Matrix3f Q = Eigen::Quaternionf::FromTwoVectors(z_old, n).toRotationMatrix();
  const Eigen::Vector3f o = T_camera_table.translation();
  const Eigen::Vector3f o_new = o - (n.dot(o) + pl.d) * n;
  return make_pose(Q * T_camera_table.linear(), o_new);
}

}  // namespace flowput::perception
