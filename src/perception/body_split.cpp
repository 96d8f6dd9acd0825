#include "perception/body_split.hpp"
#include "core/angles.hpp"
#include "perception/scene_pixels.hpp"
#include "perception/surface_distance.hpp"

#include <algorithm>
#include <cmath>

namespace flowput::perception {

namespace {

// The body points that the model explains at T_table_object: within `tolerance` of its surface
// (point-to-plane at the nearest sample when that is within 4 mm, else point-to-point) and inside
// its box grown by `margin`.
std::vector<Eigen::Vector3f> explained_points(const std::vector<Eigen::Vector3f>& points, const ObjectModel& model, const Pose& T_table_object,
                                              float margin, float tolerance) {
  std::vector<Eigen::Vector3f> out;
  const Pose T_object_table = T_table_object.inverse();
  const Eigen::Vector3f lo = model.bounds().min.array() - margin, hi = model.bounds().max.array() + margin;
  for (const Eigen::Vector3f& p : points) {
    const Eigen::Vector3f q = T_object_table * p;
    if (!((q.array() >= lo.array()).all() && (q.array() <= hi.array()).all())) continue;
    const NearestResult nr = model.nearest_fast(q);
    if (nr.index >= 0 && surface_distance(model, q, nr) <= tolerance) out.push_back(p);
  }
  return out;
}

// Where the body is in the table plane: it enters at `entry` (the mean of its points on the image
// border) and runs along `dir` (unit, top view) to its far end, `far` metres from the entry.
struct BodyAxis {
  Eigen::Vector2f entry = Eigen::Vector2f::Zero(), dir = Eigen::Vector2f::UnitX();
  float far = 0;
  bool valid = false;
};

BodyAxis body_axis(const Cluster& body, int width, int height, int margin) {
  BodyAxis a;
  Eigen::Vector2f sum = Eigen::Vector2f::Zero();
  int n = 0;
  RowCursor at(width);  // the pixels are in image order: no division per pixel
  for (size_t i = 0; i < body.pixels.size(); ++i) {
    int x, y;
    at.locate(body.pixels[i], x, y);
    if (x < margin || y < margin || x >= width - margin || y >= height - margin) {
      sum += body.points_table[i].head<2>();
      ++n;
    }
  }
  if (n == 0) return a;
  a.entry = sum / static_cast<float>(n);
  // The far end: the 99th percentile of the distances from the entry (flying pixels left out),
  // its direction that of the mean of the points beyond the 95th.
  std::vector<float> d(body.points_table.size());
  for (size_t i = 0; i < d.size(); ++i) d[i] = (body.points_table[i].head<2>() - a.entry).norm();
  std::vector<float> sorted = d;
  const size_t k99 = sorted.size() * 99 / 100, k95 = sorted.size() * 95 / 100;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(k95), sorted.end());
  const float d95 = sorted[k95];
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(k99), sorted.end());
  a.far = sorted[k99];
  Eigen::Vector2f tip = Eigen::Vector2f::Zero();
  int m = 0;
  for (size_t i = 0; i < d.size(); ++i)
    if (d[i] >= d95) tip += body.points_table[i].head<2>(), ++m;
  if (m == 0) return a;
  const Eigen::Vector2f dir = tip / static_cast<float>(m) - a.entry;
  if (dir.norm() < 1e-3f) return a;
  a.dir = dir.normalized();
  a.valid = true;
  return a;
}

Pose seed_pose(float yaw, const Eigen::Vector2f& footprint_centre_table, const Footprint& fp, float z) {
  const Eigen::Vector2f c = Eigen::Rotation2Df(yaw) * fp.center;
  return planar_pose(footprint_centre_table.x() - c.x(), footprint_centre_table.y() - c.y(), z, yaw);
}

// One seed: 6 DoF on the body's points around it, hand included (the cut-offs reach the object
// from the seed's error), then polished on the points the model explains there. A fit that runs
// away from its seed (a flat patch of arm leaves 6-DoF ICP unconstrained) is dropped before the
// confidence is computed: the ray grid of a pose far off would span most of the view.
struct SeedFit {
  IcpResult icp;
  Confidence confidence;
  int own = 0;
  bool ok = false;
};

bool near_seed(const Pose& T, const Pose& seed) {
  return T.matrix().allFinite() && translation_distance(T, seed) <= 0.05f && rotation_distance(T, seed) <= 0.6f;
}

SeedFit align_seed(const std::vector<Eigen::Vector3f>& points, const ObjectModel& model, const Pose& seed, const TrackerConfig& tracker,
                   const BodySplitConfig& cfg) {
  SeedFit f;
  const std::vector<Eigen::Vector3f> crop = points_in_model_box(points, model, seed, cfg.box_margin);
  if (crop.size() < 50) return f;
  auto strided = [&](const std::vector<Eigen::Vector3f>& v) {
    const size_t cap = static_cast<size_t>(std::max(1, tracker.max_fine_points)), step = std::max<size_t>(1, (v.size() + cap - 1) / cap);
    std::vector<Eigen::Vector3f> out;
    for (size_t i = 0; i < v.size(); i += step) out.push_back(v[i]);
    return out;
  };
  IcpConfig icp;
  icp.cutoffs = cfg.cutoffs;
  icp.max_iterations_per_stage = tracker.max_iterations_per_stage;
  icp.tukey_scale = tracker.tukey_scale;
  const IcpResult first = align_icp(strided(crop), model, seed, icp);
  if (first.inliers < 6 || !near_seed(first.T_table_object, seed)) return f;
  const std::vector<Eigen::Vector3f> own = explained_points(points, model, first.T_table_object, cfg.box_margin, cfg.explained_distance);
  if (own.size() < 30) return f;
  icp.cutoffs = {tracker.cutoffs.empty() ? 0.01f : tracker.cutoffs.back()};
  f.icp = align_icp(strided(own), model, first.T_table_object, icp);
  if (f.icp.inliers < 6 || !near_seed(f.icp.T_table_object, seed)) return f;
  f.confidence = confidence_of(points, model, f.icp.T_table_object, f.icp.inlier_rms_trimmed, tracker);
  f.own = static_cast<int>(own.size());
  f.ok = true;
  return f;
}

// Keeps the fit in `res` when it is more confident than what is there.
void consider(const SeedFit& f, int model, BodySplitResult& res) {
  if (!f.ok || (res.model >= 0 && f.confidence.value <= res.confidence.value)) return;
  res.model = model;
  res.T_table_object = f.icp.T_table_object;
  res.confidence = f.confidence;
  res.rms = f.icp.inlier_rms_trimmed;
  res.object_points = f.own;
}

// The checks of BodySplitConfig on the best fit: found, or the reason why not.
void accept(BodySplitResult& res, const BodySplitConfig& cfg) {
  if (res.model < 0) {
    res.reason = "no model fits at the body's far end (" + std::to_string(res.hypotheses) + " seeds aligned, " + std::to_string(res.narrow) +
                 " too narrow)";
    return;
  }
  const Confidence& c = res.confidence;
  const float unoccluded =
      c.visible_cells + c.occluded_cells > 0 ? static_cast<float>(c.visible_cells) / static_cast<float>(c.visible_cells + c.occluded_cells) : 0;
  if (c.value < cfg.min_confidence)
    res.reason = "best fit's confidence " + std::to_string(c.value);
  else if (c.explained < cfg.min_explained)
    res.reason = "best fit explains " + std::to_string(c.explained) + " of the visible model";
  else if (c.free_space < cfg.min_free_space)
    res.reason = "best fit's free space " + std::to_string(c.free_space);
  else if (res.rms > cfg.max_rms)
    res.reason = "best fit's RMS " + std::to_string(res.rms * 1e3f) + " mm";
  else if (unoccluded < cfg.min_unoccluded)
    res.reason = "best fit mostly hidden (" + std::to_string(unoccluded) + " of its cells in view)";
  res.found = res.reason.empty();
}

}  // namespace

BodySplitResult find_object_in_body(const Cluster& body, int width, int height, int border_margin_px, const ModelDatabase& db,
                                    const TrackerConfig& tracker, const BodySplitConfig& cfg) {
  BodySplitResult res;
  if (static_cast<int>(body.points_table.size()) < cfg.min_body_points) {
    res.reason = "body too small (" + std::to_string(body.points_table.size()) + " points)";
    return res;
  }
  const BodyAxis axis = body_axis(body, width, height, border_margin_px);
  if (!axis.valid) {
    res.reason = "no border entry or no extent";
    return res;
  }
  const Eigen::Vector2f u = axis.dir, v(-u.y(), u.x());
  const float along_angle = std::atan2(u.y(), u.x());
  // Each point's position along the body and across it, from the entry.
  std::vector<float> s(body.points_table.size()), w(body.points_table.size());
  for (size_t i = 0; i < s.size(); ++i) {
    const Eigen::Vector2f q = body.points_table[i].head<2>() - axis.entry;
    s[i] = q.dot(u), w[i] = q.dot(v);
  }
  std::vector<float> sorted = s;
  const size_t k99 = sorted.size() * 99 / 100;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(k99), sorted.end());
  const float s_far = sorted[k99];
  // The points a seed can reach: within the longest model's extent behind the far end (the
  // loops below run once per seed; an arm has thousands of points behind).
  float reach = 0;
  for (size_t m = 0; m < db.size(); ++m) reach = std::max(reach, db.footprint(m).extents.maxCoeff());
  std::vector<size_t> front_points;
  for (size_t i = 0; i < s.size(); ++i)
    if (s[i] >= s_far - reach - cfg.front_inset && s[i] <= s_far) front_points.push_back(i);
  // In the order of s, with the running sum of w from the far end: each seed below reads a range
  // of them (its front, its top quarter, its band) instead of walking all of them, per model and
  // yaw. The sets, and so every seed, are the same as a walk over all of them would give.
  std::sort(front_points.begin(), front_points.end(), [&](size_t a, size_t b) { return s[a] < s[b]; });
  std::vector<float> front_s(front_points.size());
  std::vector<double> w_suffix(front_points.size() + 1, 0.0);  // w_suffix[j]: sum of w over front_points[j..]
  for (size_t j = front_points.size(); j-- > 0;) {
    front_s[j] = s[front_points[j]];
    w_suffix[j] = w_suffix[j + 1] + w[front_points[j]];
  }
  auto first_at_least = [&](float at) { return static_cast<size_t>(std::lower_bound(front_s.begin(), front_s.end(), at) - front_s.begin()); };

  for (size_t m = 0; m < db.size(); ++m) {
    const ObjectModel& model = db.model(m);
    const Footprint& fp = db.footprint(m);
    // Yaws: the footprint's major axis along the body and across it, both ways (a round
    // footprint: every 30°, its extent the mean of the two).
    std::vector<float> yaws;
    if (fp.shape == FootprintShape::round)
      for (int k = 0; k < 12; ++k) yaws.push_back(along_angle - fp.angle + static_cast<float>(k) * kPi / 6);
    else
      for (int k = 0; k < 4; ++k) yaws.push_back(along_angle - fp.angle + static_cast<float>(k) * kPi / 2);
    for (size_t k = 0; k < yaws.size(); ++k) {
      const float extent = fp.shape == FootprintShape::round ? 0.5f * (fp.extents.x() + fp.extents.y())
                                                             : (k % 2 == 0 ? fp.extents.x() : fp.extents.y());
      // Its centre half its extent behind the far end, across the body at the mean of the
      // points there; its top at the median height of the front quarter.
      const float s_lo = s_far - extent - cfg.front_inset, s_front = s_far - 0.25f * extent - cfg.front_inset;
      const size_t j_lo = first_at_least(s_lo), j_front = first_at_least(s_front);
      const double w_sum = w_suffix[j_lo];
      const int n = static_cast<int>(front_points.size() - j_lo);
      std::vector<float> tops;
      for (size_t j = std::max(j_lo, j_front); j < front_points.size(); ++j) tops.push_back(body.points_table[front_points[j]].z());
      if (n < 10 || tops.empty()) continue;
      // The cheap test before any ICP: the body's front must be as wide as the model across the
      // body. A hand holds what it carries behind or over the object's front, never narrowing
      // it in the top view; a pointing hand's front is one finger (16 mm), which no model's
      // footprint is.
      if (cfg.min_front_width > 0) {
        const float other = fp.shape == FootprintShape::round ? extent : (k % 2 == 0 ? fp.extents.y() : fp.extents.x());
        const float b_lo = s_far - std::min(cfg.front_band.y() * extent, cfg.front_band_max), b_hi = s_far - cfg.front_band.x() * extent;
        std::vector<float> band;
        for (size_t j = first_at_least(b_lo); j < front_points.size() && front_s[j] <= b_hi; ++j) band.push_back(w[front_points[j]]);
        // The longest run of occupied 5 mm bins across the body (two points each): an object is
        // one piece; a finger and a thumb beside it are two.
        float front = 0;
        if (band.size() >= 10) {
          const auto [lo_it, hi_it] = std::minmax_element(band.begin(), band.end());
          const float bin = 0.005f;
          std::vector<int> counts(static_cast<size_t>((*hi_it - *lo_it) / bin) + 1, 0);
          for (float x : band) ++counts[static_cast<size_t>((x - *lo_it) / bin)];
          int run = 0, best = 0;
          for (int c : counts) best = std::max(best, run = c >= 2 ? run + 1 : 0);
          front = static_cast<float>(best) * bin;
        }
        if (front < cfg.min_front_width * other) {
          ++res.narrow;
          continue;
        }
      }
      std::nth_element(tops.begin(), tops.begin() + static_cast<std::ptrdiff_t>(tops.size() / 2), tops.end());
      const float z = std::max(0.0f, tops[tops.size() / 2] - model.bounds().max.z());
      const Eigen::Vector2f centre = axis.entry + u * (s_far - cfg.front_inset - 0.5f * extent) + v * static_cast<float>(w_sum / n);
      ++res.hypotheses;
      consider(align_seed(body.points_table, model, seed_pose(yaws[k], centre, fp, z), tracker, cfg), static_cast<int>(m), res);
    }
  }
  accept(res, cfg);
  return res;
}

}  // namespace flowput::perception
