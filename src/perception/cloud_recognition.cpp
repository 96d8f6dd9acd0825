#include "perception/cloud_recognition.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <deque>

#include "core/angles.hpp"
#include "core/error.hpp"
#include "perception/cloud_model.hpp"
#include "perception/point_to_plane.hpp"
#include "perception/point_tree.hpp"
#include "perception/surface_distance.hpp"

namespace flowput::perception {

struct CloudScene::Index {
  PointsAdaptor adaptor;
  PointTree tree;
  explicit Index(const std::vector<Eigen::Vector3f>* pts) : adaptor{pts}, tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10)) {
    tree.buildIndex();
  }
};

CloudScene::CloudScene() = default;
CloudScene::~CloudScene() = default;
CloudScene::CloudScene(CloudScene&&) noexcept = default;
CloudScene& CloudScene::operator=(CloudScene&&) noexcept = default;

CloudScene::Nearest CloudScene::nearest(const Eigen::Vector3f& p, float max_distance) const {
  Nearest n;
  if (!index || above.empty()) return n;
  size_t i = 0;
  float d2 = 0;
  nanoflann::KNNResultSet<float> r(1);
  r.init(&i, &d2);
  index->tree.findNeighbors(r, p.data(), nanoflann::SearchParams(10));
  if (r.size() == 0 || d2 > max_distance * max_distance) return n;
  n.index = static_cast<int>(i);
  n.distance = std::sqrt(d2);
  // Within 1.5 point spacings the scene's surface is its tangent plane there (a grid-subsampled
  // cloud's points are ~spacing apart, so a point between them is that far from the nearest).
  n.surface_distance = n.distance <= 1.5f * spacing ? std::abs((p - above[i]).dot(above_normals[i])) : n.distance;
  return n;
}

std::vector<int> CloudScene::within(const Eigen::Vector3f& p, float radius) const {
  std::vector<int> out;
  if (!index || above.empty()) return out;
  std::vector<std::pair<unsigned, float>> m;
  index->tree.radiusSearch(p.data(), radius * radius, m, nanoflann::SearchParams(10, 0, false));
  out.reserve(m.size());
  for (const auto& [i, d] : m) out.push_back(static_cast<int>(i));
  return out;
}

CloudScene segment_cloud(const PointSet& cloud, const CloudSegmentationConfig& cfg) {
  CloudScene s;
  PointSet pts;
  const bool normals = cloud.normals.size() == cloud.points.size();
  for (size_t i = 0; i < cloud.points.size(); ++i)
    if (cloud.points[i].allFinite() && cloud.points[i].z() > 0) {
      pts.points.push_back(cloud.points[i]);
      if (normals) pts.normals.push_back(cloud.normals[i]);
    }
  pts.width = static_cast<int>(pts.points.size()), pts.height = 1;
  if (pts.points.size() < 100) throw InputError("segment_cloud", std::to_string(pts.points.size()) + " finite points in front of the camera, need 100");
  s.spacing = median_spacing(pts.points);

  // The desk: RANSAC + least squares, then again with the band widened to the measured noise.
  TablePlaneConfig tc = cfg.table;
  for (int pass = 0; pass < 2; ++pass) {
    s.plane = fit_table_plane(pts, tc);
    if (!s.plane.ok) break;
    tc.inlier_band = std::max(cfg.table.inlier_band, 4.5f * s.plane.rms);
  }
  if (!s.plane.ok) {
    s.reason = "no desk plane: " + s.plane.reason;
    return s;
  }
  s.T_camera_table = s.plane.T_camera_table;
  s.min_height = std::max(cfg.min_height, 3 * s.plane.rms);
  const float min_height = s.min_height;
  PointSet above;
  for (size_t i = 0; i < pts.points.size(); ++i)
    if (s.plane.plane_camera.signed_distance(pts.points[i]) > min_height) {
      above.points.push_back(pts.points[i]);
      if (normals) above.normals.push_back(pts.normals[i]);
    }
  above.width = static_cast<int>(above.points.size()), above.height = 1;
  if (!normals && above.points.size() > 16) {
    NormalEstimationConfig nc;
    nc.project_to_plane = false;
    nc.viewpoint = Eigen::Vector3f::Zero();
    estimate_normals(above, nc);
  }
  s.above = std::move(above.points);
  s.above_normals = std::move(above.normals);
  s.above_normals.resize(s.above.size(), Eigen::Vector3f::UnitZ());
  for (size_t i = 0; i < s.above.size(); ++i) {
    Eigen::Vector3f& n = s.above_normals[i];
    n.normalize();
    if (n.dot(s.above[i]) > 0) n = -n;  // towards the camera at the origin
  }
  s.index = std::make_unique<CloudScene::Index>(&s.above);

  // Euclidean clusters: region growing over the k-d tree.
  const float tol = cfg.cluster_tolerance > 0 ? cfg.cluster_tolerance : 2.5f * s.spacing;
  const Pose T_table_camera = s.T_camera_table.inverse();
  std::vector<char> seen(s.above.size(), 0);
  for (size_t seed = 0; seed < s.above.size(); ++seed) {
    if (seen[seed]) continue;
    CloudCluster c;
    std::deque<int> queue{static_cast<int>(seed)};
    seen[seed] = 1;
    while (!queue.empty()) {
      const int i = queue.front();
      queue.pop_front();
      c.indices.push_back(i);
      for (const int j : s.within(s.above[static_cast<size_t>(i)], tol))
        if (!seen[static_cast<size_t>(j)]) seen[static_cast<size_t>(j)] = 1, queue.push_back(j);
    }
    if (static_cast<int>(c.indices.size()) < cfg.min_cluster_points) continue;
    c.extent_min = Eigen::Vector2f::Constant(1e9f), c.extent_max = Eigen::Vector2f::Constant(-1e9f);
    for (const int i : c.indices) {
      const Eigen::Vector3f& p = s.above[static_cast<size_t>(i)];
      c.centroid += p;
      const Eigen::Vector3f q = T_table_camera * p;
      c.extent_min = c.extent_min.cwiseMin(q.head<2>()), c.extent_max = c.extent_max.cwiseMax(q.head<2>());
      c.height = std::max(c.height, q.z());
    }
    c.centroid /= static_cast<float>(c.indices.size());
    s.clusters.push_back(std::move(c));
  }
  std::sort(s.clusters.begin(), s.clusters.end(), [](const CloudCluster& a, const CloudCluster& b) { return a.indices.size() > b.indices.size(); });
  s.ok = true;
  return s;
}

PartialModel::PartialModel(ObjectModel m) : model(std::move(m)) {
  const PointSet& t = model.tracking();
  Eigen::Vector3f v = Eigen::Vector3f::Zero();
  for (size_t i = 0; i < t.points.size(); ++i) centre += t.points[i], v += t.normals[i];
  centre /= static_cast<float>(std::max<size_t>(1, t.points.size()));
  // The samples are equally spaced, so their mean normal is the area-weighted mean normal.
  view = v.norm() > 1e-6f ? Eigen::Vector3f(v.normalized()) : Eigen::Vector3f::UnitZ();
  for (const auto& p : t.points) radius = std::max(radius, (p - centre).norm());
  // ICP on at most ~600 samples, the score on at most ~6000 (evenly strided: the tracking cloud
  // is 2 mm Poisson-disk samples, so a stride keeps it even).
  const size_t icp_step = std::max<size_t>(1, t.points.size() / 600), score_step = std::max<size_t>(1, t.points.size() / 6000);
  for (size_t i = 0; i < t.points.size(); i += icp_step) icp_points.push_back(t.points[i]), icp_normals.push_back(t.normals[i]);
  for (size_t i = 0; i < t.points.size(); i += score_step) score_points.push_back(t.points[i]), score_normals.push_back(t.normals[i]);
}

namespace {

bool visible(const Eigen::Vector3f& p_cam, const Eigen::Vector3f& n_cam, float min_cos) { return -n_cam.dot(p_cam) > min_cos * p_cam.norm(); }

// Rotation taking a onto b (unit vectors), the shortest one.
Eigen::Matrix3f rotation_between(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  return Eigen::Quaternionf::FromTwoVectors(a, b).toRotationMatrix();
}

// Share of the visible ICP samples with a scene point within `reach`: ranks coarse alignments.
float coarse_share(const CloudScene& scene, const PartialModel& m, const Pose& T, float reach, float visible_cos) {
  int vis = 0, in = 0;
  for (size_t i = 0; i < m.icp_points.size(); ++i) {
    const Eigen::Vector3f p = T * m.icp_points[i], n = T.linear() * m.icp_normals[i];
    if (!visible(p, n, visible_cos) || p.dot(scene.plane.plane_camera.normal) + scene.plane.plane_camera.d < scene.min_height) continue;
    ++vis;
    in += scene.nearest(p, reach).index >= 0;
  }
  return vis > 0 ? static_cast<float>(in) / static_cast<float>(vis) : 0;
}

float fit_cost(const PartialFit& f) { return (1 - f.inlier_share) + f.unexplained_share + 0.2f * f.inlier_rms / 0.003f; }

}  // namespace

PartialFit score_partial(const CloudScene& scene, const PartialModel& m, const Pose& T, const PartialRecognitionConfig& cfg) {
  PartialFit f;
  f.T_camera_object = T;
  double sq = 0;
  int in = 0, below = 0;
  for (size_t i = 0; i < m.score_points.size(); ++i) {
    const Eigen::Vector3f p = T * m.score_points[i], n = T.linear() * m.score_normals[i];
    // An object rests on the desk, it does not sink into it.
    if (scene.plane.plane_camera.signed_distance(p) < -cfg.inlier_distance) ++below;
    if (!visible(p, n, cfg.visible_cos)) continue;
    // Below the desk cut (plus the inlier distance) the scene's points were removed as desk.
    if (scene.plane.plane_camera.signed_distance(p) < scene.min_height + cfg.inlier_distance) continue;
    ++f.visible;
    const CloudScene::Nearest q = scene.nearest(p, 3 * cfg.inlier_distance + 1.5f * scene.spacing);
    if (q.index < 0 || q.surface_distance > cfg.inlier_distance) continue;
    ++in;
    sq += static_cast<double>(q.surface_distance) * q.surface_distance;
  }
  f.inlier_share = f.visible > 0 ? static_cast<float>(in) / static_cast<float>(f.visible) : 0;
  f.inlier_rms = in > 0 ? static_cast<float>(std::sqrt(sq / in)) : 0;

  // The scene the model can explain: the points inside its bounding box (plus a margin) at the pose.
  const Pose Tinv = T.inverse();
  const Aabb& b = m.model.bounds();
  int unexplained = 0;
  for (const int i : scene.within(T * m.centre, m.radius + cfg.box_margin)) {
    const Eigen::Vector3f q = Tinv * scene.above[static_cast<size_t>(i)];
    if ((q.array() < b.min.array() - cfg.box_margin).any() || (q.array() > b.max.array() + cfg.box_margin).any()) continue;
    ++f.box_points;
    const NearestResult nn = m.model.nearest(q);
    if (nn.index < 0 || surface_distance(m.model, q, nn) > cfg.inlier_distance) ++unexplained;
  }
  f.unexplained_share = f.box_points > 0 ? static_cast<float>(unexplained) / static_cast<float>(f.box_points) : 1;

  f.below_share = static_cast<float>(below) / static_cast<float>(std::max<size_t>(1, m.score_points.size()));
  f.visible_share = static_cast<float>(f.visible) / static_cast<float>(std::max<size_t>(1, m.score_points.size()));
  if (f.below_share > cfg.max_below_share)
    f.reason = std::to_string(static_cast<int>(100 * f.below_share)) + " % of the model below the desk";
  else if (f.visible_share < cfg.min_visible_share)
    f.reason = "only " + std::to_string(f.visible) + " model points face the camera above the desk";
  else if (f.visible < 50) f.reason = "only " + std::to_string(f.visible) + " model points face the camera";
  else if (f.inlier_share < cfg.min_inlier_share)
    f.reason = "model -> scene: " + std::to_string(static_cast<int>(100 * f.inlier_share)) + " % of the visible model within " +
               std::to_string(cfg.inlier_distance * 1000) + " mm of the scene";
  else if (f.inlier_rms > cfg.max_inlier_rms) f.reason = "model -> scene RMS " + std::to_string(f.inlier_rms * 1000) + " mm";
  else if (f.unexplained_share > cfg.max_unexplained_share)
    f.reason = std::to_string(static_cast<int>(100 * f.unexplained_share)) + " % of the scene inside the model's box is off its surface";
  f.found = f.reason.empty();
  return f;
}

Pose align_partial(const CloudScene& scene, const PartialModel& m, const Pose& T0, const std::vector<float>& cutoffs, int iterations,
                   float visible_cos) {
  Pose T = T0;
  for (const float cut : cutoffs) {
    for (int it = 0; it < iterations; ++it) {
      PointToPlaneSystem system;
      const Eigen::Vector3f o = T * m.centre;
      for (size_t i = 0; i < m.icp_points.size(); ++i) {
        const Eigen::Vector3f p = T * m.icp_points[i], n = T.linear() * m.icp_normals[i];
        if (!visible(p, n, visible_cos)) continue;
        const CloudScene::Nearest q = scene.nearest(p, cut);
        if (q.index < 0) continue;
        const Eigen::Vector3f& qn = scene.above_normals[static_cast<size_t>(q.index)];
        if (qn.dot(n) < 0.3f) continue;  // a surface facing another way is not this one
        system.add(p, scene.above[static_cast<size_t>(q.index)], qn, o);
      }
      if (system.count() < 12) break;
      const PointToPlaneStep step = solve_point_to_plane(system);
      if (!step.finite) break;
      T = apply_point_to_plane_step(T, step.delta, o);
      if (step.delta.tail<3>().norm() < 1e-5 && step.delta.head<3>().norm() < 1e-4) break;
    }
  }
  return T;
}

namespace {

// The candidate starts for points around `centroid` (camera frame): the model's up is the desk's
// normal for each direction across its view axis, its view axis turned to the camera, then yaws.
std::vector<Pose> candidate_starts(const CloudScene& scene, const PartialModel& m, const Eigen::Vector3f& centroid,
                                   const PartialRecognitionConfig& cfg) {
  std::vector<Pose> out;
  const Eigen::Vector3f N = scene.T_camera_table.linear().col(2);  // desk normal, towards the camera
  Eigen::Vector3f to_cam = -centroid;
  to_cam -= to_cam.dot(N) * N;
  if (to_cam.norm() < 1e-6f) to_cam = scene.T_camera_table.linear().col(0);
  to_cam.normalize();
  // A basis across the view axis.
  Eigen::Vector3f e1 = m.view.unitOrthogonal(), e2 = m.view.cross(e1);
  const int n_up = std::max(1, cfg.up_directions);
  for (int k = 0; k < n_up; ++k) {
    const float a = 2 * kPi * static_cast<float>(k) / static_cast<float>(n_up);
    const Eigen::Vector3f up = std::cos(a) * e1 + std::sin(a) * e2;
    const Eigen::Matrix3f R1 = rotation_between(up, N);
    Eigen::Vector3f v = R1 * m.view;
    v -= v.dot(N) * N;
    const float yaw0 = std::atan2(v.cross(to_cam).dot(N), v.dot(to_cam));
    for (const float off : cfg.yaw_offsets_deg) {
      const Eigen::Matrix3f R = Eigen::AngleAxisf(yaw0 + off * kPi / 180, N).toRotationMatrix() * R1;
      Pose T = Pose::Identity();
      T.linear() = R;
      T.translation() = centroid - R * m.centre;
      out.push_back(T);
    }
  }
  return out;
}

}  // namespace

PartialRecognition recognize_partial(const CloudScene& scene, const PartialModel& m, const PartialRecognitionConfig& cfg) {
  PartialRecognition out;
  if (!scene.ok) return out;
  const Pose T_table_camera = scene.T_camera_table.inverse();
  // Scene points a cluster of this model needs: half its surface (≈ one 2 mm sample per 4 mm²)
  // at the cloud's spacing, times min_cluster_share.
  const float need = cfg.min_cluster_share * 0.5f * static_cast<float>(m.model.tracking().size()) * 4e-6f / (scene.spacing * scene.spacing);
  for (size_t ci = 0; ci < scene.clusters.size(); ++ci) {
    const CloudCluster& c = scene.clusters[ci];
    ClusterRecognition cr;
    cr.cluster = static_cast<int>(ci);
    if (static_cast<float>(c.indices.size()) < need) {
      cr.best.reason = "cluster of " + std::to_string(c.indices.size()) + " points, the model needs about " +
                       std::to_string(static_cast<int>(need));
      out.clusters.push_back(cr);
      continue;
    }
    // Windows: the whole cluster, or model-sized windows inside one wider than the model.
    std::vector<Eigen::Vector3f> starts;
    const Eigen::Vector2f size = c.extent_max - c.extent_min;
    if (size.maxCoeff() <= 2.2f * m.radius) {
      starts.push_back(c.centroid);
    } else {
      const float step = cfg.window_step * m.radius;
      for (float x = c.extent_min.x(); x <= c.extent_max.x() + 1e-6f; x += step)
        for (float y = c.extent_min.y(); y <= c.extent_max.y() + 1e-6f; y += step) {
          Eigen::Vector3f sum = Eigen::Vector3f::Zero();
          int n = 0;
          for (const int i : c.indices) {
            const Eigen::Vector3f q = T_table_camera * scene.above[static_cast<size_t>(i)];
            if ((q.head<2>() - Eigen::Vector2f(x, y)).norm() <= m.radius) sum += scene.above[static_cast<size_t>(i)], ++n;
          }
          if (static_cast<float>(n) >= need) starts.push_back(sum / static_cast<float>(n));
        }
    }
    // Every start through the coarse stages, then the most promising few through the rest.
    const size_t n_coarse = std::min(cfg.coarse_stages, cfg.icp_cutoffs.size());
    const std::vector<float> coarse(cfg.icp_cutoffs.begin(), cfg.icp_cutoffs.begin() + static_cast<std::ptrdiff_t>(n_coarse));
    const std::vector<float> fine(cfg.icp_cutoffs.begin() + static_cast<std::ptrdiff_t>(n_coarse), cfg.icp_cutoffs.end());
    std::vector<std::pair<float, Pose>> ranked;
    for (const Eigen::Vector3f& centroid : starts)
      for (const Pose& T0 : candidate_starts(scene, m, centroid, cfg)) {
        const Pose T = align_partial(scene, m, T0, coarse, cfg.icp_iterations, cfg.visible_cos);
        ranked.emplace_back(coarse_share(scene, m, T, 2 * cfg.inlier_distance, cfg.visible_cos), T);
        ++cr.best.candidates;
      }
    std::sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
    if (ranked.size() > cfg.refined_candidates) ranked.resize(cfg.refined_candidates);
    bool have = false;
    for (const auto& [share, T1] : ranked) {
      const Pose T = align_partial(scene, m, T1, fine, cfg.icp_iterations, cfg.visible_cos);
      PartialFit f = score_partial(scene, m, T, cfg);
      f.cluster = cr.cluster;
      f.candidates = cr.best.candidates;
      // The fit must stay on this cluster: its centre's nearest scene point belongs to it.
      const CloudScene::Nearest nc = scene.nearest(T * m.centre, m.radius);
      if (nc.index < 0 || std::find(c.indices.begin(), c.indices.end(), nc.index) == c.indices.end()) continue;
      if (!have || (f.found && !cr.best.found) || (f.found == cr.best.found && fit_cost(f) < fit_cost(cr.best))) {
        cr.best = f;
        have = true;
      }
    }
    if (!have) cr.best.reason = "every candidate left the cluster";
    if (cr.best.found && (!out.best.found || fit_cost(cr.best) < fit_cost(out.best))) out.best = cr.best;
    out.clusters.push_back(cr);
  }
  if (!out.best.found) out.best.reason = "no cluster fits the model";
  return out;
}

FollowStep follow_partial(const CloudScene& scene, const PartialModel& m, const Pose* T_previous, const PartialRecognitionConfig& cfg) {
  FollowStep s;
  if (T_previous) {
    const Pose T = align_partial(scene, m, *T_previous, cfg.follow_cutoffs, cfg.icp_iterations, cfg.visible_cos);
    s.fit = score_partial(scene, m, T, cfg);
    if (s.fit.found) {
      s.tracked = true;
      return s;
    }
  }
  s.fit = recognize_partial(scene, m, cfg).best;
  s.recognised = s.fit.found;
  return s;
}

}  // namespace flowput::perception
