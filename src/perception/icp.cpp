#include "perception/icp.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <vector>

#include "perception/point_to_plane.hpp"

namespace flowput::perception {


// The planar update (ω about the table's z axis through the object's origin o, then a shift v in
// x, y) and the 6-DoF one (ω about an axis through o, then a shift v: the point-to-plane core,
// point_to_plane.hpp, with its policy for unconstrained directions) share the loop below. Turning about o rather than the table's origin keeps the rotation and translation columns
// of the normal equations apart (lever arms of centimetres, not of the object's distance from the
// table's origin), which keeps them well conditioned. The
// normal equations are summed as the upper triangle of AᵀA in plain doubles (Eigen's 6 × 6
// outer product per point cost more than the nearest-sample look-up itself).
IcpResult align_icp(const std::vector<Eigen::Vector3f>& scene, const ObjectModel& model, const Pose& T_init, const IcpConfig& cfg) {
  IcpResult res;
  Pose T = T_init;
  const PointSet& cloud = model.tracking();
  const bool prior = cfg.planar && cfg.use_prior && cfg.prior_yaw_sigma > 0 && cfg.prior_translation_sigma > 0;
  const double n2 = static_cast<double>(cfg.noise_sigma) * cfg.noise_sigma;
  const double w_yaw = prior ? n2 / (static_cast<double>(cfg.prior_yaw_sigma) * cfg.prior_yaw_sigma) : 0.0;
  const double w_t = prior ? n2 / (static_cast<double>(cfg.prior_translation_sigma) * cfg.prior_translation_sigma) : 0.0;
  // The rotation's convergence threshold: converged_rotation, or converged_rim over the rim (the
  // bounds' farthest corner from the object's origin: in the table plane for the planar turn).
  float converged_rotation = cfg.converged_rotation;
  if (cfg.converged_rim > 0) {
    const Aabb& b = model.bounds();
    float rim = 0;
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3f c((k & 1) ? b.max.x() : b.min.x(), (k & 2) ? b.max.y() : b.min.y(), (k & 4) ? b.max.z() : b.min.z());
      rim = std::max(rim, cfg.planar ? c.head<2>().norm() : c.norm());
    }
    if (rim > 0) converged_rotation = cfg.converged_rim / rim;
  }
  // The scene in the object frame and its look-ups, per iteration (buffers reused between calls).
  thread_local std::vector<Eigen::Vector3f> p_objects;
  thread_local std::vector<NearestResult> nearest;
  for (size_t stage = 0; stage < cfg.cutoffs.size(); ++stage) {
    const float cutoff = cfg.cutoffs[stage];
    const bool robust = cfg.tukey_scale > 0 && stage + 1 == cfg.cutoffs.size();
    const float inv_kernel = robust ? 1.0f / cfg.tukey_scale : 0.0f;
    const bool p2p = cfg.planar && cfg.point_to_point_last && stage + 1 == cfg.cutoffs.size();
    bool converged = false;
    for (int it = 0; it < cfg.max_iterations_per_stage; ++it) {
      ++res.iterations;
      const Pose T_object_table = T.inverse();
      const Eigen::Matrix3f R = T.linear();
      const Eigen::Vector3f o = T.translation();
      // Linearised point-to-plane error, residual r = (p − q')·n with q' the moved model point.
      // Planar: q' = o + R_z(ω)(q − o) + v, J = ((q − o) × n)_z, n_x, n_y (3 unknowns).
      // 6 DoF: q' = q + ω × (q − o) + v, J = ((q − o) × n, n).
      double a[21] = {0};  // planar and point-to-point: upper triangle, row by row
      double bb[6] = {0};
      PointToPlaneSystem six;  // 6 DoF
      int used = 0;
      const bool grid_only = cfg.grid_correspondences && !p2p;
      const float cutoff2 = cutoff * cutoff;
      // The look-ups in one batch (ObjectModel::nearest_fast's span form: its cache misses
      // overlap), the same answers as one by one.
      if (!grid_only) {
        p_objects.resize(scene.size());
        for (size_t i = 0; i < scene.size(); ++i) p_objects[i] = T_object_table * scene[i];
        nearest.resize(scene.size());
        model.nearest_fast(p_objects, nearest);
      }
      for (size_t pi = 0; pi < scene.size(); ++pi) {
        const Eigen::Vector3f& p = scene[pi];
        NearestResult nn;
        if (grid_only) {
          const Eigen::Vector3f p_object = T_object_table * p;
          nn.index = model.grid_sample(p_object);
          if (nn.index < 0) {
            nn = model.nearest_fast(p_object);  // off the grid: farther than its margin, the k-d tree
            if (nn.index < 0 || nn.distance > cutoff) continue;
          } else if ((cloud.points[static_cast<size_t>(nn.index)] - p_object).squaredNorm() > cutoff2) {
            continue;
          }
        } else {
          nn = nearest[pi];
          if (nn.index < 0 || nn.distance > cutoff) continue;
        }
        const Eigen::Vector3f q = T * cloud.points[static_cast<size_t>(nn.index)];
        const Eigen::Vector3f n = R * cloud.normals[static_cast<size_t>(nn.index)];
        if (p2p) {
          // Rows x and y of p − q' with q' = o + R_z(ω)(q − o) + v: ∂/∂ω = ẑ × (q − o).
          const float ex = p.x() - q.x(), ey = p.y() - q.y();
          float w = 1;
          if (robust) {
            const float u2 = (ex * ex + ey * ey) * inv_kernel * inv_kernel;
            if (u2 >= 1) continue;
            w = (1 - u2) * (1 - u2);
          }
          ++used;
          const double lx = q.x() - o.x(), ly = q.y() - o.y();
          a[0] += w * (lx * lx + ly * ly);
          a[1] += w * -ly;
          a[2] += w * lx;
          a[3] += w;
          a[5] += w;
          bb[0] += w * (-ly * ex + lx * ey);
          bb[1] += static_cast<double>(w) * ex;
          bb[2] += static_cast<double>(w) * ey;
          continue;
        }
        const float r = (p - q).dot(n);
        float w = 1;
        if (robust) {
          const float u = r * inv_kernel;
          if (u * u >= 1) continue;
          w = (1 - u * u) * (1 - u * u);
        }
        ++used;
        const double wr = static_cast<double>(w) * r;
        if (cfg.planar) {
          const double j0 = static_cast<double>((q.x() - o.x()) * n.y() - (q.y() - o.y()) * n.x());
          const double j1 = n.x(), j2 = n.y();
          const double wj0 = w * j0, wj1 = w * j1;
          a[0] += wj0 * j0;
          a[1] += wj0 * j1;
          a[2] += wj0 * j2;
          a[3] += wj1 * j1;
          a[4] += wj1 * j2;
          a[5] += static_cast<double>(w) * j2 * j2;
          bb[0] += wr * j0;
          bb[1] += wr * j1;
          bb[2] += wr * j2;
        } else {
          six.add_row((q - o).cross(n), n, r, w);
        }
      }
      if (used < 6) break;
      if (cfg.planar) {
        Eigen::Matrix3d A;
        A << a[0], a[1], a[2], a[1], a[3], a[4], a[2], a[4], a[5];
        Eigen::Vector3d b(bb[0], bb[1], bb[2]);
        // The points' information on the yaw with the translation free (the Schur complement; it
        // does not depend on the point the rotation is taken about).
        const Eigen::Matrix2d At = A.block<2, 2>(1, 1);
        const Eigen::Vector2d c = A.block<2, 1>(1, 0);
        res.yaw_information = static_cast<float>(A(0, 0) - c.dot(At.ldlt().solve(c)));
        if (prior) {
          // Gaussian around T_prior, weighted noise² / σ² (A is Σ J Jᵀ without the 1 / noise² factor):
          // the yaw turns by ω, the origin moves by v.
          const Eigen::Matrix3f Rd = cfg.T_prior.linear() * R.transpose();
          const double dyaw = std::atan2(static_cast<double>(Rd(1, 0)), static_cast<double>(Rd(0, 0)));
          A(0, 0) += w_yaw;
          b(0) += w_yaw * dyaw;
          A(1, 1) += w_t;
          A(2, 2) += w_t;
          b(1) += w_t * static_cast<double>(cfg.T_prior.translation().x() - o.x());
          b(2) += w_t * static_cast<double>(cfg.T_prior.translation().y() - o.y());
        }
        const Eigen::Vector3d d = A.ldlt().solve(b);
        if (!d.allFinite()) break;
        const float cz = static_cast<float>(std::cos(d(0))), sz = static_cast<float>(std::sin(d(0)));
        Eigen::Matrix3f Rz;
        Rz << cz, -sz, 0, sz, cz, 0, 0, 0, 1;
        T.linear() = Rz * R;
        T.translation() = o + Eigen::Vector3f(static_cast<float>(d(1)), static_cast<float>(d(2)), 0.0f);
        if (std::hypot(d(1), d(2)) < cfg.converged_translation && std::abs(d(0)) < converged_rotation) {
          converged = true;
          break;
        }
      } else {
        const PointToPlaneStep step = solve_point_to_plane(six, {.degenerate_ratio = static_cast<double>(cfg.degenerate_ratio)});
        if (!step.finite) break;
        const Vector6d& delta = step.delta;
        T = apply_point_to_plane_step(T, delta, o);
        if (delta.tail<3>().norm() < cfg.converged_translation && delta.head<3>().norm() < converged_rotation) {
          converged = true;
          break;
        }
      }
    }
    res.converged = converged;
  }
  // Final inlier statistics at the last cut-off. nearest_fast: its grid reaches past the model's
  // bounds by more than the fine cut-off; within ObjectModelConfig::exact_shell of the surface it
  // is the exact nearest sample, farther out the nearest or one beside it (2 mm apart), a k-d tree
  // query's answer at a fraction of its cost.
  res.T_table_object = T;
  if (!cfg.final_statistics) return res;
  const float cutoff = cfg.cutoffs.empty() ? 0.025f : cfg.cutoffs.back();
  const Pose T_object_table = T.inverse();
  double sum2 = 0;
  thread_local std::vector<float> d2;
  d2.clear();
  p_objects.resize(scene.size());
  for (size_t i = 0; i < scene.size(); ++i) p_objects[i] = T_object_table * scene[i];
  nearest.resize(scene.size());
  model.nearest_fast(p_objects, nearest);
  for (const NearestResult& nn : nearest) {
    if (nn.index >= 0 && nn.distance <= cutoff) {
      ++res.inliers;
      d2.push_back(nn.distance * nn.distance);
      sum2 += static_cast<double>(nn.distance) * nn.distance;
    }
  }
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
