#include "perception/track_eval.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>
#include <string>

namespace flowput::perception {

namespace {
float quantile(std::vector<float> v, double q) {
  if (v.empty()) return 0;
  const size_t k = static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// The model turned by `angle` about its symmetry axis, in its own frame.
Pose turn_about_axis(const Eigen::Vector2f& axis, float angle) {
  const Eigen::Vector3f a(axis.x(), axis.y(), 0);
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisf(angle, Eigen::Vector3f::UnitZ()).toRotationMatrix();
  T.translation() = a - T.linear() * a;
  return T;
}

bool within(const Pose& est, const Pose& truth, const TrackEvalCriteria& c) {
  const Eigen::Vector3f d = (est.translation() - truth.translation()).cwiseAbs();
  return d.maxCoeff() <= c.max_translation_axis && rotation_distance(est, truth) <= c.max_rotation;
}
}  // namespace

Pose nearest_symmetric_pose(const Pose& estimate, const Pose& truth, const ModelSymmetry& s) {
  if (s.order < 0) throw std::invalid_argument("nearest_symmetric_pose: symmetry order " + std::to_string(s.order) + " is negative");
  if (s.order == 1) return truth;
  // The estimate in the truth's object frame; its turn about the object's z axis.
  const Eigen::Matrix3f R = truth.linear().transpose() * estimate.linear();
  const float yaw = std::atan2(R(1, 0), R(0, 0));
  if (s.order == 0) return truth * turn_about_axis(s.axis, yaw);
  // Each of the order copies; the one nearest in rotation (then in position).
  Pose best = truth;
  float best_r = rotation_distance(estimate, truth), best_t = translation_distance(estimate, truth);
  for (int k = 1; k < s.order; ++k) {
    const Pose copy = truth * turn_about_axis(s.axis, 2.0f * static_cast<float>(M_PI) * static_cast<float>(k) / static_cast<float>(s.order));
    const float r = rotation_distance(estimate, copy), t = translation_distance(estimate, copy);
    if (r < best_r - 1e-6f || (r <= best_r + 1e-6f && t < best_t)) best = copy, best_r = r, best_t = t;
  }
  return best;
}

std::vector<ObjectTrackEval> evaluate_tracking(const std::vector<GtPose>& gt, const std::vector<EstimatedPose>& estimates,
                                               const TrackEvalCriteria& c) {
  // Ground-truth objects are told apart by model and order of appearance within a frame.
  std::map<int, std::vector<const GtPose*>> gt_by_frame;
  std::map<int, std::vector<const EstimatedPose*>> est_by_frame;
  for (const auto& g : gt) gt_by_frame[g.frame].push_back(&g);
  for (const auto& e : estimates) est_by_frame[e.frame].push_back(&e);

  std::vector<ObjectTrackEval> out;
  std::vector<std::vector<float>> terr, rerr;
  for (const auto& [frame, objects] : gt_by_frame) {
    std::map<std::string, int> seen;  // per model: how many of its copies so far in this frame
    for (const GtPose* g : objects) {
      const int copy = seen[g->model]++;
      // The k-th copy of a model is the k-th ObjectTrackEval of that model.
      int slot = -1, count = 0;
      for (size_t i = 0; i < out.size(); ++i)
        if (out[i].model == g->model && count++ == copy) slot = static_cast<int>(i);
      if (slot < 0) {
        ObjectTrackEval e;
        e.model = g->model;
        e.gt_index = static_cast<int>(out.size());
        out.push_back(e);
        terr.emplace_back();
        rerr.emplace_back();
        slot = static_cast<int>(out.size()) - 1;
      }
      ObjectTrackEval& ev = out[static_cast<size_t>(slot)];
      if (g->visible_share < c.min_visible_share) continue;
      if (ev.first_visible_frame < 0) ev.first_visible_frame = frame;
      // The nearest tracked estimate of the same model.
      const EstimatedPose* best = nullptr;
      float best_d = 0.05f;
      for (const EstimatedPose* e : est_by_frame[frame]) {
        if (e->model != g->model || !e->tracked) continue;
        const float d = translation_distance(e->T_table_object, g->T_table_object);
        if (d < best_d) best_d = d, best = e;
      }
      // Against the symmetric copy of the truth nearest the estimate.
      const auto sym = c.symmetry.find(g->model);
      const Pose truth = best && sym != c.symmetry.end() ? nearest_symmetric_pose(best->T_table_object, g->T_table_object, sym->second)
                                                         : g->T_table_object;
      const bool ok = best && within(best->T_table_object, truth, c);
      if (ev.recognised_frame < 0) {
        if (!ok) continue;
        ev.recognised_frame = frame;
      }
      ++ev.frames_counted;
      if (!best) {
        ++ev.frames_lost;
        continue;
      }
      ev.frames_within += ok;
      terr[static_cast<size_t>(slot)].push_back(translation_distance(best->T_table_object, truth));
      rerr[static_cast<size_t>(slot)].push_back(rotation_distance(best->T_table_object, truth));
    }
  }
  for (size_t i = 0; i < out.size(); ++i) {
    ObjectTrackEval& ev = out[i];
    ev.translation_median = quantile(terr[i], 0.5);
    ev.translation_p95 = quantile(terr[i], 0.95);
    ev.translation_max = terr[i].empty() ? 0 : *std::max_element(terr[i].begin(), terr[i].end());
    ev.rotation_median = quantile(rerr[i], 0.5);
    ev.rotation_p95 = quantile(rerr[i], 0.95);
    ev.rotation_max = rerr[i].empty() ? 0 : *std::max_element(rerr[i].begin(), rerr[i].end());
    ev.success = ev.recognised_frame >= 0 && ev.frames_within == ev.frames_counted;
  }
  return out;
}

}  // namespace flowput::perception
