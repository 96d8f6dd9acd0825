#pragma once
// One Gauss–Newton step of 6-DoF point-to-plane alignment over correspondences the caller found
// (as small_gicp separates correspondence search from the solver): the normal equations
// Σ w (r − J δ)², their solution with one policy for the directions the correspondences leave
// unconstrained, and the update applied to a pose. Tracking (`align_icp`, 6 DoF), scanning
// (`scan.cpp`) and cloud recognition (`align_partial`) each find their own correspondences
// (a model's nearest sample, a k-d tree, a cut-off and a visibility test) and share this core.
//
// The update δ = (ω, v) (radians, metres) moves a point x to x + ω × (x − o) + v to first order:
// a turn by ω about the pivot o, then a shift by v. A pivot near the points (an object's origin or
// centre) keeps the rotation and translation columns apart and the system well conditioned.
// One correspondence pairs a moving point x with a target point y and a unit normal n (of either
// surface; it is held fixed over the step): residual r = (y − x)·n, Jacobian J = ((x − o) × n, n),
// so r − J·δ is the residual after the step.
//
// Degenerate directions: δ is solved in the eigenbasis of A = Σ w J Jᵀ, and a direction whose
// eigenvalue is at most `degenerate_ratio` × the largest is left unchanged (δ has no component
// along it). Points on one plane constrain only the shift along its normal and the two tilts;
// there A is singular up to rounding, and a plain Cholesky solve divides the rounding noise of b
// by an eigenvalue of ≈ 1e-15: steps of metres (a held box seen by its top alone, before the
// policy, took a 33 cm step). Damping (A + λI) would instead shrink every direction's step.
//
// Not thread-safe per object; a system is a value (no allocation), one per solve.
#include <Eigen/Core>

#include "core/pose.hpp"

namespace flowput::perception {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

struct PointToPlaneConfig {
  // Share of the largest eigenvalue of A at or below which a direction is not solved for
  // (dimensionless). 1e-6: a direction 1000× less certain (in σ) than the best is noise; genuinely
  // weak ones (a few side points of a box seen from above, ≈ 1e-3 of the best) are still solved.
  double degenerate_ratio = 1e-6;
};

// The normal equations, summed per correspondence as the upper triangle of A in doubles (an
// Eigen 6 × 6 outer product per point cost more than tracking's nearest-sample look-up).
class PointToPlaneSystem {
 public:
  // One correspondence: moving point x, target point y, unit normal n, pivot o (all in the frame
  // the step is taken in), weight w ≥ 0 (a robust kernel's; 1 for plain least squares).
  void add(const Eigen::Vector3f& x, const Eigen::Vector3f& y, const Eigen::Vector3f& n, const Eigen::Vector3f& o, float w = 1) {
    add_row((x - o).cross(n), n, (y - x).dot(n), w);
  }
  // The same from its parts: lever × normal c = (x − o) × n, the normal n, the residual r.
  void add_row(const Eigen::Vector3f& c, const Eigen::Vector3f& n, float r, float w = 1) {
    const double J[6] = {c.x(), c.y(), c.z(), n.x(), n.y(), n.z()};
    const double wr = static_cast<double>(w) * r;
    int k = 0;
    for (int i = 0; i < 6; ++i) {
      const double wji = w * J[i];
      b_[i] += wr * J[i];
      for (int j = i; j < 6; ++j) a_[k++] += wji * J[j];
    }
    ++count_;
  }
  int count() const { return count_; }       // correspondences added
  Matrix6d information() const;              // A = Σ w J Jᵀ (m² for the rotation block)
  Vector6d gradient() const;                 // b = Σ w J r

 private:
  double a_[21] = {};  // upper triangle of A, row by row
  double b_[6] = {};
  int count_ = 0;
};

struct PointToPlaneStep {
  Vector6d delta = Vector6d::Zero();  // (ω radians, v metres); zero along unconstrained directions
  int constrained = 0;                // directions solved for, 0..6
  bool finite = true;                 // false: A or b held a NaN or an infinity (δ is not usable)
};

// The least-squares step A δ = b with the policy above. An empty system gives δ = 0.
PointToPlaneStep solve_point_to_plane(const PointToPlaneSystem& system, const PointToPlaneConfig& cfg = {});

// T_to_from after the step: the rotation R = exp(ω) (the turn by |ω| about ω / |ω|) applied
// about the pivot o, then the shift v: R·T.linear(), R (t − o) + o + v. o in T's "to" frame.
Pose apply_point_to_plane_step(const Pose& T, const Vector6d& delta, const Eigen::Vector3f& pivot);

}  // namespace flowput::perception
