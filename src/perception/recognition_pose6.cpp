#include "perception/recognition_pose6.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <unordered_map>

#include "core/angles.hpp"
#include "perception/cloud_model.hpp"
#include "perception/icp.hpp"
#include "perception/point_sampling.hpp"
#include "perception/point_tree.hpp"
#include "perception/surface_distance.hpp"

namespace flowput::perception {

namespace {

std::uint64_t key2(int x, int y) { return cell_key(x, y, 0); }

bool distinct(const std::vector<Eigen::Vector3f>& have, const Eigen::Vector3f& d, float min_angle) {
  const float c = std::cos(min_angle);
  return std::none_of(have.begin(), have.end(), [&](const Eigen::Vector3f& h) { return h.dot(d) > c; });
}

std::string mm(float m) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f mm", static_cast<double>(m) * 1000.0);
  return b;
}
std::string two(float v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", static_cast<double>(v));
  return b;
}

// What the score needs of the cluster, built once per cluster.
struct ClusterView {
  std::vector<Eigen::Vector3f> raw;    // table frame
  std::vector<Eigen::Vector3f> fine;   // voxel centroids, table frame
  std::vector<std::uint64_t> fine_bin; // angular bin of each fine point
  PointsAdaptor adaptor;
  std::unique_ptr<PointTree> tree;     // over raw
  float angle_cell = 0;                // the angular grid's cell (tan units: x/z, y/z)
  Pose T_camera_table = Pose::Identity();
};

std::uint64_t bin_of(const Eigen::Vector3f& p_camera, float a) {
  return key2(cell_of(p_camera.x() / p_camera.z(), a), cell_of(p_camera.y() / p_camera.z(), a));
}

ClusterView make_view(const std::vector<Eigen::Vector3f>& cluster_table, const Pose& T_camera_table, const UnknownUpConfig& cfg) {
  ClusterView v;
  v.raw = cluster_table;
  v.fine = voxel_downsample(cluster_table, cfg.voxel);
  v.T_camera_table = T_camera_table;
  std::vector<float> z;
  z.reserve(v.fine.size());
  for (const auto& p : v.fine) z.push_back((T_camera_table * p).z());
  std::nth_element(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(z.size() / 2), z.end());
  const float depth = std::max(0.05f, z[z.size() / 2]);
  v.angle_cell = cfg.view_cell / depth;
  for (const auto& p : v.fine) v.fine_bin.push_back(bin_of(T_camera_table * p, v.angle_cell));
  v.adaptor.pts = &v.raw;
  v.tree = std::make_unique<PointTree>(3, v.adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  v.tree->buildIndex();
  return v;
}

bool near_any(const ClusterView& v, const Eigen::Vector3f& q, float radius) {
  size_t idx = 0;
  float d2 = 0;
  nanoflann::KNNResultSet<float> r(1);
  r.init(&idx, &d2);
  v.tree->findNeighbors(r, q.data(), nanoflann::SearchParams(10));
  return r.size() > 0 && d2 <= radius * radius;
}

struct Score {
  float score = 0, coverage = 0, overlap = 0;
  int visible = 0;
  std::vector<Eigen::Vector3f> inside;  // fine cluster points inside the silhouette
  float cost(const UnknownUpConfig& cfg) const { return score + cfg.distance_cap * (1 - coverage); }
  bool accepted(const UnknownUpConfig& cfg) const {
    return visible >= cfg.min_visible && score <= cfg.max_mean_distance && coverage >= cfg.min_coverage && overlap >= cfg.min_overlap;
  }
};

// `coarse`: the quick version for ranking the planar candidates: at most ~2500 model samples on
// an angular grid twice as coarse, at most 500 cluster voxels scored.
Score score_pose(const ClusterView& v, const ObjectModel& model, const Pose& T_table_model, const UnknownUpConfig& cfg, bool coarse = false) {
  Score s;
  const PointSet& t = model.tracking();
  const size_t stride = coarse ? std::max<size_t>(1, t.size() / 2500) : 1;
  const float a = coarse ? 2 * v.angle_cell : v.angle_cell;
  const Pose T_cm = v.T_camera_table * T_table_model;
  const Eigen::Matrix3f R = T_cm.linear();
  // Angular z-buffer over all the model's samples: the front-most depth per cell.
  std::vector<Eigen::Vector3f> pc(t.size());
  std::vector<std::uint64_t> bins(t.size());
  std::unordered_map<std::uint64_t, float> front;
  front.reserve(t.size() / 2);
  for (size_t i = 0; i < t.size(); i += stride) {
    pc[i] = T_cm * t.points[i];
    if (!(pc[i].z() > 0.01f)) {
      bins[i] = ~std::uint64_t{0};
      continue;
    }
    bins[i] = bin_of(pc[i], a);
    auto [it, fresh] = front.try_emplace(bins[i], pc[i].z());
    if (!fresh) it->second = std::min(it->second, pc[i].z());
  }
  // Visible samples: facing the camera and front-most along their ray.
  std::vector<size_t> vis;
  for (size_t i = 0; i < t.size(); i += stride) {
    if (bins[i] == ~std::uint64_t{0}) continue;
    const Eigen::Vector3f n = R * t.normals[i];
    if (n.dot(-pc[i].normalized()) <= cfg.facing_cos) continue;
    if (pc[i].z() > front[bins[i]] + cfg.occlusion_depth) continue;
    vis.push_back(i);
  }
  s.visible = static_cast<int>(vis.size() * stride);
  if (!vis.empty()) {
    const size_t step = std::max<size_t>(1, vis.size() / (coarse ? 300 : 1500));
    int n = 0, hit = 0;
    for (size_t k = 0; k < vis.size(); k += step, ++n)
      if (near_any(v, T_table_model * t.points[vis[k]], cfg.coverage_radius)) ++hit;
    s.coverage = static_cast<float>(hit) / static_cast<float>(n);
  }
  // The cluster inside the silhouette, and its distance to the model.
  const Pose T_model_table = T_table_model.inverse();
  double sum = 0;
  const size_t fstep = coarse ? std::max<size_t>(1, v.fine.size() / 500) : 1;
  size_t considered = 0;
  for (size_t k = 0; k < v.fine.size(); k += fstep) {
    ++considered;
    if (!front.count(coarse ? bin_of(v.T_camera_table * v.fine[k], a) : v.fine_bin[k])) continue;
    s.inside.push_back(v.fine[k]);
    const Eigen::Vector3f o = T_model_table * v.fine[k];
    // Off the model's distance grid (more than ObjectModelConfig::fast_margin, 12 mm, beyond its
    // bounds) a point is farther than the cap: no search.
    if (model.grid_sample(o) < 0) {
      sum += cfg.distance_cap;
      continue;
    }
    const NearestResult nn = model.nearest_fast(o);
    sum += nn.index >= 0 ? std::min(surface_distance(model, o, nn), cfg.distance_cap) : cfg.distance_cap;
  }
  s.overlap = considered == 0 ? 0.0f : static_cast<float>(s.inside.size()) / static_cast<float>(considered);
  s.score = s.inside.empty() ? cfg.distance_cap : static_cast<float>(sum / static_cast<double>(s.inside.size()));
  return s;
}

// The points (table frame) within `margin` of the model's bounding box at T: the others cannot
// be ICP inliers at any cut-off up to `margin`, and each of them would cost a k-d tree search.
std::vector<Eigen::Vector3f> near_model(const std::vector<Eigen::Vector3f>& points, const ObjectModel& model, const Pose& T_table_model,
                                        float margin) {
  const Pose T_model_table = T_table_model.inverse();
  const Eigen::Vector3f lo = model.bounds().min.array() - margin, hi = model.bounds().max.array() + margin;
  std::vector<Eigen::Vector3f> out;
  out.reserve(points.size());
  for (const auto& p : points) {
    const Eigen::Vector3f o = T_model_table * p;
    if ((o.array() >= lo.array()).all() && (o.array() <= hi.array()).all()) out.push_back(p);
  }
  return out;
}

UnknownUpResult to_result(const Score& s, const Pose& T_table_model, const Pose& T_model_file) {
  UnknownUpResult r;
  r.T_table_model = T_table_model;
  r.T_table_file = T_table_model * T_model_file;
  r.score = s.score;
  r.coverage = s.coverage;
  r.overlap = s.overlap;
  r.visible = s.visible;
  return r;
}

}  // namespace

std::vector<Eigen::Vector3f> candidate_up_directions(const PointSet& cloud, const UnknownUpConfig& cfg) {
  if (cloud.normals.size() != cloud.points.size()) throw std::invalid_argument("candidate_up_directions: the cloud needs one normal per point");
  std::vector<size_t> idx;
  for (size_t i = 0; i < cloud.size(); ++i)
    if (cloud.points[i].allFinite() && cloud.normals[i].allFinite() && cloud.normals[i].norm() > 0.5f) idx.push_back(i);
  if (idx.size() < 10) throw std::invalid_argument("candidate_up_directions: " + std::to_string(idx.size()) + " valid points, need 10");
  std::vector<Eigen::Vector3f> ups;
  const auto add = [&](Eigen::Vector3f d) {
    d.normalize();
    for (const Eigen::Vector3f& c : {d, Eigen::Vector3f(-d)})
      if (distinct(ups, c, cfg.distinct_up)) ups.push_back(c);
  };
  // Large planar faces: the sample point whose (normal, plane) gathers the most points, its
  // inliers removed, again. Normals within 15° and within face_inlier_distance of the plane.
  std::vector<char> used(idx.size(), 0);
  const float cos15 = std::cos(15 * kPi / 180);
  const size_t step = std::max<size_t>(1, idx.size() / 300);
  for (int f = 0; f < cfg.max_faces; ++f) {
    size_t best = 0;
    int best_n = 0;
    for (size_t s = 0; s < idx.size(); s += step) {
      if (used[s]) continue;
      const Eigen::Vector3f& p = cloud.points[idx[s]];
      const Eigen::Vector3f& n = cloud.normals[idx[s]];
      int cnt = 0;
      for (size_t j = 0; j < idx.size(); ++j)
        if (!used[j] && cloud.normals[idx[j]].dot(n) > cos15 && std::abs((cloud.points[idx[j]] - p).dot(n)) < cfg.face_inlier_distance) ++cnt;
      if (cnt > best_n) best_n = cnt, best = s;
    }
    if (best_n < cfg.face_min_share * static_cast<float>(idx.size())) break;
    // The face's normal: the smallest principal axis of its inliers, oriented like their normals.
    const Eigen::Vector3f p0 = cloud.points[idx[best]], n0 = cloud.normals[idx[best]];
    std::vector<size_t> in;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (size_t j = 0; j < idx.size(); ++j)
      if (!used[j] && cloud.normals[idx[j]].dot(n0) > cos15 && std::abs((cloud.points[idx[j]] - p0).dot(n0)) < cfg.face_inlier_distance) {
        in.push_back(j);
        c += cloud.points[idx[j]].cast<double>();
      }
    c /= static_cast<double>(in.size());
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (const size_t j : in) {
      const Eigen::Vector3d d = cloud.points[idx[j]].cast<double>() - c;
      C += d * d.transpose();
      used[j] = 1;
    }
    Eigen::Vector3f n = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(C).eigenvectors().col(0).cast<float>();
    if (n.dot(n0) < 0) n = -n;
    add(n);
  }
  // ± the principal axes of the whole cloud.
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const size_t i : idx) c += cloud.points[i].cast<double>();
  c /= static_cast<double>(idx.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const size_t i : idx) {
    const Eigen::Vector3d d = cloud.points[i].cast<double>() - c;
    C += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  for (int k = 2; k >= 0; --k) add(es.eigenvectors().col(k).cast<float>());
  return ups;
}

struct UnknownUpModel::Impl {
  std::string name;
  ObjectModel model;
  Pose T_model_file;
  std::vector<Eigen::Vector3f> ups;
};

namespace {
// The cloud's centroid at the origin and its principal axes along x, y, z (largest first): the
// tightest axis-aligned box, so the model's distance grid (ObjectModel::nearest_fast) has the
// fewest cells.
Pose principal_frame(const PointSet& cloud) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  size_t n = 0;
  for (const auto& p : cloud.points)
    if (p.allFinite()) c += p.cast<double>(), ++n;
  if (n == 0) throw std::invalid_argument("UnknownUpModel: no finite point");
  c /= static_cast<double>(n);
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& p : cloud.points)
    if (p.allFinite()) {
      const Eigen::Vector3d d = p.cast<double>() - c;
      C += d * d.transpose();
    }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  Eigen::Matrix3f R;  // rows: the principal axes, largest first, right-handed
  R.row(0) = es.eigenvectors().col(2).cast<float>().transpose();
  R.row(1) = es.eigenvectors().col(1).cast<float>().transpose();
  R.row(2) = R.row(0).cross(R.row(1)).normalized();
  return make_pose(R, -R * c.cast<float>());
}
}  // namespace

UnknownUpModel::UnknownUpModel(std::string name, const PointSet& cloud_file, const UnknownUpConfig& cfg) {
  if (cloud_file.normals.size() != cloud_file.points.size())
    throw std::invalid_argument("UnknownUpModel '" + name + "': the cloud needs normals (estimate_normals)");
  const Pose T = principal_frame(cloud_file);
  const PointSet cloud_model = transformed(cloud_file, T);
  std::vector<Eigen::Vector3f> ups = candidate_up_directions(cloud_model, cfg);
  CloudModelConfig mc;
  mc.model.tracking_spacing = cfg.model_spacing;
  ObjectModel m = model_from_cloud(name, cloud_model, mc);
  impl_ = std::make_unique<Impl>(Impl{std::move(name), std::move(m), T, std::move(ups)});
}
UnknownUpModel::~UnknownUpModel() = default;
UnknownUpModel::UnknownUpModel(UnknownUpModel&&) noexcept = default;
UnknownUpModel& UnknownUpModel::operator=(UnknownUpModel&&) noexcept = default;
const std::string& UnknownUpModel::name() const { return impl_->name; }
const ObjectModel& UnknownUpModel::model() const { return impl_->model; }
const Pose& UnknownUpModel::T_model_file() const { return impl_->T_model_file; }
const std::vector<Eigen::Vector3f>& UnknownUpModel::ups() const { return impl_->ups; }

UnknownUpResult score_unknown_up(const std::vector<Eigen::Vector3f>& cluster_table, const UnknownUpModel& model, const Pose& T_table_model,
                                 const Pose& T_camera_table, const UnknownUpConfig& cfg) {
  if (cluster_table.size() < 10) {
    UnknownUpResult r;
    r.reason = "too few cluster points (" + std::to_string(cluster_table.size()) + ")";
    return r;
  }
  const ClusterView v = make_view(cluster_table, T_camera_table, cfg);
  const Score s = score_pose(v, model.model(), T_table_model, cfg);
  UnknownUpResult r = to_result(s, T_table_model, model.T_model_file());
  r.found = s.accepted(cfg);
  return r;
}

UnknownUpResult recognize_unknown_up(const std::vector<Eigen::Vector3f>& cluster_table, const UnknownUpModel& um, const Pose& T_camera_table,
                                     const UnknownUpConfig& cfg) {
  UnknownUpResult res;
  if (cluster_table.size() < 10) {
    res.reason = "too few cluster points (" + std::to_string(cluster_table.size()) + ")";
    return res;
  }
  const ClusterView v = make_view(cluster_table, T_camera_table, cfg);
  if (v.fine.size() < 10) {
    res.reason = "too few cluster voxels (" + std::to_string(v.fine.size()) + " of " + mm(cfg.voxel) + ")";
    return res;
  }
  const ObjectModel& model = um.model();
  const PointSet& t = model.tracking();
  Eigen::Vector2f ccl = Eigen::Vector2f::Zero();
  for (const auto& p : v.fine) ccl += p.head<2>();
  ccl /= static_cast<float>(v.fine.size());
  const std::vector<Eigen::Vector3f> icp_points = thin(v.fine, cfg.max_icp_points);
  std::vector<float> zs;
  zs.reserve(v.fine.size());
  for (const auto& p : v.fine) zs.push_back(p.z());
  const auto zq = zs.begin() + static_cast<std::ptrdiff_t>(0.98 * static_cast<double>(zs.size() - 1));
  std::nth_element(zs.begin(), zq, zs.end());
  const float cluster_height = *zq;
  int gated_in = 0;

  IcpConfig planar;
  planar.planar = true;
  planar.cutoffs = cfg.planar_cutoffs;
  planar.max_iterations_per_stage = cfg.planar_iterations;
  IcpConfig full;
  full.planar = false;
  full.cutoffs = cfg.full_cutoffs;
  full.max_iterations_per_stage = cfg.full_iterations;

  struct Cand {
    Pose T;
    Score s;
    int up;
  };
  std::vector<Cand> cands;
  const size_t tstep = std::max<size_t>(1, t.size() / 2000);
  for (size_t u = 0; u < um.ups().size(); ++u) {
    const Eigen::Matrix3f R = rest_rotation(um.ups()[u]);
    std::vector<float> h;
    for (size_t i = 0; i < t.size(); i += tstep) h.push_back((R * t.points[i]).z());
    const auto q = h.begin() + static_cast<std::ptrdiff_t>(0.005 * static_cast<double>(h.size() - 1));
    std::nth_element(h.begin(), q, h.end());
    const float lowest = *q;
    // Height gate: rested on this up, the model must stand about as high as the cluster (its
    // 98th percentile; the top of an object on a table faces the camera, so both see it).
    const auto top = h.begin() + static_cast<std::ptrdiff_t>(0.98 * static_cast<double>(h.size() - 1));
    std::nth_element(h.begin(), top, h.end());
    const float model_height = *top - lowest;
    if (std::abs(model_height - cluster_height) > cfg.height_tolerance + cfg.height_tolerance_share * cluster_height) continue;
    ++gated_in;
    for (int k = 0; k < cfg.yaw_steps; ++k) {
      const float yaw = 2 * kPi * static_cast<float>(k) / static_cast<float>(cfg.yaw_steps);
      Pose T = make_pose(Eigen::AngleAxisf(yaw, Eigen::Vector3f::UnitZ()).toRotationMatrix() * R, Eigen::Vector3f(0, 0, -lowest));
      // Put the centroid of what the camera would see of the model on the cluster's (a partial
      // model's centroid is not its object's: it lies towards the faces its own camera saw).
      T.translation().head<2>() = ccl;
      for (int it = 0; it < 2; ++it) {
        Eigen::Vector2f cv = Eigen::Vector2f::Zero();
        int n = 0;
        const Pose T_cm = v.T_camera_table * T;
        for (size_t i = 0; i < t.size(); i += tstep) {
          const Eigen::Vector3f pc = T_cm * t.points[i];
          if ((T_cm.linear() * t.normals[i]).dot(-pc.normalized()) > cfg.facing_cos) cv += (T * t.points[i]).head<2>(), ++n;
        }
        if (n == 0) break;
        T.translation().head<2>() += ccl - cv / static_cast<float>(n);
      }
      const std::vector<Eigen::Vector3f> near = near_model(icp_points, model, T, cfg.planar_cutoffs.empty() ? 0.0f : cfg.planar_cutoffs.front());
      if (near.size() < 10) continue;
      const IcpResult r = align_icp(near, model, T, planar);
      Cand c{r.T_table_object, score_pose(v, model, r.T_table_object, cfg, true), static_cast<int>(u)};
      cands.push_back(std::move(c));
    }
  }
  res.candidates = static_cast<int>(cands.size());
  if (gated_in == 0) {
    res.reason = "'" + um.name() + "' rested on none of its " + std::to_string(um.ups().size()) + " candidate faces is as high as the cluster (" +
                 mm(cluster_height) + ")";
    return res;
  }
  std::sort(cands.begin(), cands.end(), [&](const Cand& a, const Cand& b) { return a.s.cost(cfg) < b.s.cost(cfg); });
  const size_t n_refine = std::min(cands.size(), static_cast<size_t>(std::max(0, cfg.refine_candidates)));
  for (size_t i = 0; i < n_refine; ++i) {
    Cand& c = cands[i];
    c.s = score_pose(v, model, c.T, cfg);
    for (int round = 0; round < cfg.rounds; ++round) {
      if (c.s.inside.size() < 10) break;
      const IcpResult r =
          align_icp(thin(near_model(c.s.inside, model, c.T, cfg.full_cutoffs.empty() ? 0.0f : cfg.full_cutoffs.front()), cfg.max_icp_points), model,
                    c.T, full);
      Score s = score_pose(v, model, r.T_table_object, cfg);
      if (s.cost(cfg) > c.s.cost(cfg)) break;  // ICP made it worse: keep the better pose
      c.T = r.T_table_object;
      c.s = std::move(s);
    }
  }
  const Cand* best = nullptr;
  const Cand* nearest = nullptr;
  for (size_t i = 0; i < n_refine; ++i) {
    const Cand& c = cands[i];
    if (!nearest || c.s.cost(cfg) < nearest->s.cost(cfg)) nearest = &c;
    if (c.s.accepted(cfg) && (!best || c.s.cost(cfg) < best->s.cost(cfg))) best = &c;
  }
  if (!best) {
    if (!nearest) {
      res.reason = "no candidate pose";
      return res;
    }
    UnknownUpResult r = to_result(nearest->s, nearest->T, um.T_model_file());
    r.up = nearest->up;
    r.candidates = res.candidates;
    r.reason = "'" + um.name() + "' does not fit (any up): closest mean distance " + mm(r.score) + " (max " + mm(cfg.max_mean_distance) +
               "), coverage " + two(r.coverage) + " (min " + two(cfg.min_coverage) + "), overlap " + two(r.overlap) + " (min " +
               two(cfg.min_overlap) + "), " + std::to_string(r.visible) + " visible samples (min " + std::to_string(cfg.min_visible) + ")";
    return r;
  }
  UnknownUpResult r = to_result(best->s, best->T, um.T_model_file());
  r.found = true;
  r.up = best->up;
  r.candidates = res.candidates;
  return r;
}

UnknownUpConfig scaled_unknown_up_config(const SceneSetup& setup, UnknownUpConfig base) {
  base.max_mean_distance = std::max(base.max_mean_distance, setup.recognition.max_mean_distance);
  base.coverage_radius = std::max(base.coverage_radius, setup.recognition.coverage_radius);
  base.view_cell = std::max(base.view_cell, 2 * setup.scale.pixel_m);
  return base;
}

std::vector<UnknownUpObject> recognize_scene_unknown_up(const SceneRecognition& rec, const SceneSetup& setup,
                                                        const std::vector<UnknownUpModel>& models, const UnknownUpConfig& cfg) {
  std::vector<UnknownUpObject> out;
  for (const SceneObject& o : rec.clusters) {
    if (o.recognition.found || o.cluster < 0) continue;
    const Cluster& c = rec.pre.clusters[static_cast<size_t>(o.cluster)];
    UnknownUpObject u;
    u.cluster = o.cluster;
    float best_cost = std::numeric_limits<float>::infinity();
    bool best_found = false;
    for (size_t m = 0; m < models.size(); ++m) {
      UnknownUpResult r = recognize_unknown_up(c.points_table, models[m], setup.T_camera_table, cfg);
      const float cost = r.score + cfg.distance_cap * (1 - r.coverage);
      // An accepted fit beats any rejected one; among equals, the lower cost.
      if ((r.found && !best_found) || (r.found == best_found && cost < best_cost)) {
        best_cost = cost;
        best_found = r.found;
        u.model = r.found ? static_cast<int>(m) : -1;
        u.result = std::move(r);
      }
    }
    if (u.result.found) u.T_camera_file = setup.T_camera_table * u.result.T_table_file;
    out.push_back(std::move(u));
  }
  return out;
}

}  // namespace flowput::perception
