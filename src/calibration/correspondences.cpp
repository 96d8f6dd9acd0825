#include "calibration/correspondences.hpp"

#include <Eigen/Dense>

#include <cmath>
#include <stdexcept>

namespace flowput::calibration {

DepthImage average_depth(const std::vector<DepthImage>& frames, float min_valid_share, float max_temporal_std_m) {
  if (frames.empty()) throw std::invalid_argument("average_depth: no depth frames");
  const int w = frames[0].width, h = frames[0].height;
  std::vector<double> sum(static_cast<size_t>(w) * h, 0.0), sq(sum.size(), 0.0);
  std::vector<int> count(sum.size(), 0);
  for (const auto& f : frames) {
    if (f.width != w || f.height != h) throw std::invalid_argument("average_depth: depth frames differ in size");
    for (size_t i = 0; i < sum.size(); ++i)
      if (f.data[i] > 0) sum[i] += f.data[i], sq[i] += double(f.data[i]) * f.data[i], ++count[i];
  }
  DepthImage out(w, h, 0.0f);
  const int need = std::max(1, static_cast<int>(std::ceil(min_valid_share * frames.size())));
  for (size_t i = 0; i < sum.size(); ++i) {
    if (count[i] < need) continue;
    const double mean = sum[i] / count[i];
    // Flying pixels at depth edges mix foreground and background in some frames only: their
    // mean is biased, their spread over time gives them away.
    if (count[i] > 2 && std::sqrt(std::max(0.0, sq[i] / count[i] - mean * mean)) > max_temporal_std_m) continue;
    out.data[i] = static_cast<float>(mean);
  }
  return out;
}

namespace {

struct Sample {
  double dx, dy, u, v;
  Eigen::Vector3d p;
  bool keep = true;
};

// Least squares a + b·dx + c·dy over the kept samples, for u and v at once.
bool fit_affine(const std::vector<Sample>& s, Eigen::Vector3d& cu, Eigen::Vector3d& cv) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d bu = Eigen::Vector3d::Zero(), bv = Eigen::Vector3d::Zero();
  int n = 0;
  for (const auto& q : s) {
    if (!q.keep) continue;
    const Eigen::Vector3d r(1, q.dx, q.dy);
    A += r * r.transpose();
    bu += r * q.u;
    bv += r * q.v;
    ++n;
  }
  if (n < 6) return false;
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(A);
  if (ldlt.info() != Eigen::Success) return false;
  cu = ldlt.solve(bu);
  cv = ldlt.solve(bv);
  return true;
}

}  // namespace

std::vector<Correspondence> make_correspondences(const DecodedImage& decoded, const DepthImage& depth,
                                                 const CameraModel& camera, int view, const CorrespondenceConfig& cfg) {
  if (decoded.width != depth.width || decoded.height != depth.height || camera.width != depth.width ||
      camera.height != depth.height)
    throw std::invalid_argument("make_correspondences: decoded image, depth and camera differ in size");
  const int W = depth.width, H = depth.height, r = cfg.window_radius;
  // The camera rays once (undistorting is iterative).
  std::vector<Eigen::Vector3d> rays(static_cast<size_t>(W) * H);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) rays[static_cast<size_t>(y) * W + x] = camera.pixel_ray(x, y);

  std::vector<Correspondence> out;
  std::vector<Sample> s;
  for (int y = r; y < H - r; y += cfg.stride)
    for (int x = r; x < W - r; x += cfg.stride) {
      const float zc = depth.at(x, y);
      if (zc <= 0 || !decoded.decoded(x, y)) continue;
      const double uc = decoded.u.at(x, y), vc = decoded.v.at(x, y);
      s.clear();
      for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx) {
          const int xx = x + dx, yy = y + dy;
          const float z = depth.at(xx, yy);
          if (z <= 0 || std::abs(z - zc) > cfg.max_depth_jump_m || !decoded.decoded(xx, yy)) continue;
          const double u = decoded.u.at(xx, yy), v = decoded.v.at(xx, yy);
          // A neighbour whose code is far from the centre's is another surface or a mis-decode.
          if (std::abs(u - uc) > 4.0 * (r + 1) || std::abs(v - vc) > 4.0 * (r + 1)) continue;
          s.push_back({double(dx), double(dy), u, v, rays[static_cast<size_t>(yy) * W + xx] * z});
        }
      if (static_cast<int>(s.size()) < cfg.min_window_samples) continue;
      // Affine fit, then drop the neighbours it does not explain (seams, single bit errors) and refit.
      Eigen::Vector3d cu, cv;
      if (!fit_affine(s, cu, cv)) continue;
      for (int pass = 0; pass < 2; ++pass) {
        int kept = 0;
        for (auto& q : s) {
          const double eu = cu.dot(Eigen::Vector3d(1, q.dx, q.dy)) - q.u, ev = cv.dot(Eigen::Vector3d(1, q.dx, q.dy)) - q.v;
          q.keep = std::abs(eu) <= cfg.max_decode_residual_px && std::abs(ev) <= cfg.max_decode_residual_px;
          kept += q.keep;
        }
        if (kept < cfg.min_window_samples || !fit_affine(s, cu, cv)) {
          kept = 0;
          cu.setConstant(std::nan(""));
        }
        if (kept == 0) break;
      }
      if (!std::isfinite(cu.x())) continue;
      double sq = 0;
      int n = 0;
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (const auto& q : s)
        if (q.keep) {
          const double eu = cu.dot(Eigen::Vector3d(1, q.dx, q.dy)) - q.u, ev = cv.dot(Eigen::Vector3d(1, q.dx, q.dy)) - q.v;
          sq += eu * eu + ev * ev;
          mean += q.p;
          ++n;
        }
      // Quantisation alone gives an RMS of sqrt(2/12) ≈ 0.41 px in 2D; more means a bad window.
      if (std::sqrt(sq / n) > cfg.max_fit_rms_px * std::sqrt(2.0)) continue;
      // Local plane of the same samples (PCA), the centre ray intersected with it.
      mean /= n;
      Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
      for (const auto& q : s)
        if (q.keep) C += (q.p - mean) * (q.p - mean).transpose();
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
      const Eigen::Vector3d normal = es.eigenvectors().col(0);
      if (std::sqrt(std::max(0.0, es.eigenvalues()(0)) / n) > cfg.max_plane_rms_m) continue;
      const Eigen::Vector3d& ray = rays[static_cast<size_t>(y) * W + x];
      const double denom = normal.dot(ray);
      if (std::abs(denom) < 1e-3) continue;
      const double t = normal.dot(mean) / denom;
      if (!(t > 0) || std::abs(t - zc) > cfg.max_depth_jump_m) continue;
      Correspondence c;
      c.p_camera = ray * t;
      c.projector_px = {cu.x(), cv.x()};
      c.camera_px = {x, y};
      c.view = view;
      out.push_back(c);
    }
  return out;
}

}  // namespace flowput::calibration
