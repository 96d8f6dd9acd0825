#include "perception/scan.hpp"
#include "core/angles.hpp"
#include "perception/point_sampling.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <map>
#include <numeric>
#include <unordered_map>

#include "core/depth_cloud.hpp"
#include "core/error.hpp"
#include "io/surface_sampling.hpp"
#include "perception/cloud_model.hpp"
#include "perception/point_to_plane.hpp"
#include "perception/point_tree.hpp"
#include "perception/sensor_scale.hpp"

namespace flowput::perception {

namespace {

using VecAdaptor = PointsAdaptor;
using Tree = PointTree;

// Points with a k-d tree over them.
struct Indexed {
  std::vector<Eigen::Vector3f> points, normals;
  VecAdaptor adaptor{&points};
  std::unique_ptr<Tree> tree;
  void build() {
    adaptor.pts = &points;
    tree = std::make_unique<Tree>(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
    tree->buildIndex();
  }
  // Index and squared distance of the nearest point.
  std::pair<size_t, float> nearest(const Eigen::Vector3f& p) const {
    size_t idx = 0;
    float d2 = std::numeric_limits<float>::infinity();
    nanoflann::KNNResultSet<float> r(1);
    r.init(&idx, &d2);
    tree->findNeighbors(r, p.data(), nanoflann::SearchParams(10));
    return {idx, d2};
  }
};

// Point-to-plane ICP of `view` (table frame) onto the model, updating T (table → model): the
// nearest model sample within the cut-off, the step by the point-to-plane core about the model's
// origin.
void icp(const std::vector<Eigen::Vector3f>& view, const Indexed& model, Pose& T, const std::vector<float>& cutoffs, int iterations) {
  for (const float cutoff : cutoffs) {
    const float c2 = cutoff * cutoff;
    for (int it = 0; it < iterations; ++it) {
      PointToPlaneSystem system;
      for (const auto& p : view) {
        const Eigen::Vector3f q = T * p;
        const auto [i, d2] = model.nearest(q);
        if (d2 > c2) continue;
        system.add(q, model.points[i], model.normals[i], Eigen::Vector3f::Zero());
      }
      if (system.count() < 12) return;
      const PointToPlaneStep step = solve_point_to_plane(system);
      if (!step.finite) return;
      T = apply_point_to_plane_step(T, step.delta, Eigen::Vector3f::Zero());
      if (step.delta.tail<3>().norm() < 2e-5 && step.delta.head<3>().norm() < 2e-4) break;
    }
  }
}

// Share of view points within `dist` of the model at T, and their RMS distance.
std::pair<float, float> overlap(const std::vector<Eigen::Vector3f>& view, const Indexed& model, const Pose& T, float dist) {
  if (view.empty()) return {0.0f, 0.0f};
  int in = 0;
  double sum2 = 0;
  for (const auto& p : view) {
    const float d2 = model.nearest(T * p).second;
    if (d2 <= dist * dist) ++in, sum2 += d2;
  }
  return {static_cast<float>(in) / static_cast<float>(view.size()), in ? static_cast<float>(std::sqrt(sum2 / in)) : 0.0f};
}

struct CellKey {
  static std::int64_t of(const Eigen::Vector3i& c) {
    return (static_cast<std::int64_t>(c.x() + (1 << 20)) << 42) | (static_cast<std::int64_t>(c.y() + (1 << 20)) << 21) |
           static_cast<std::int64_t>(c.z() + (1 << 20));
  }
};

struct Cell {
  Eigen::Vector3d sum_p = Eigen::Vector3d::Zero();
  Eigen::Vector3d sum_n = Eigen::Vector3d::Zero();
  int count = 0;
  int frames = 0;
  int last_frame = -1;
  Eigen::Vector3i index;
};
using CellMap = std::unordered_map<std::int64_t, Cell>;

// A view's points (table frame) into the cells of the model frame at T (table → model).
void add_to_cells(CellMap& cells, const PointSet& view, const Pose& T, int frame_id, float voxel) {
  const Eigen::Matrix3f R = T.linear();
  for (size_t i = 0; i < view.size(); ++i) {
    const Eigen::Vector3f p = T * view.points[i];
    const Eigen::Vector3i c = (p / voxel).array().floor().cast<int>();
    Cell& cell = cells[CellKey::of(c)];
    cell.index = c;
    cell.sum_p += p.cast<double>();
    cell.sum_n += (R * view.normals[i]).cast<double>();
    ++cell.count;
    if (cell.last_frame != frame_id) cell.last_frame = frame_id, ++cell.frames;
  }
}

// The cells' means and normals, with a k-d tree over them.
void cells_to_model(const CellMap& cells, Indexed& model) {
  model.points.clear();
  model.normals.clear();
  for (const auto& [k, cell] : cells) {
    model.points.push_back((cell.sum_p / cell.count).cast<float>());
    const Eigen::Vector3d n = cell.sum_n.norm() > 1e-9 ? Eigen::Vector3d(cell.sum_n.normalized()) : Eigen::Vector3d::UnitZ();
    model.normals.push_back(n.cast<float>());
  }
  model.build();
}

// The outcome of a hypothesis search for one view.
struct Search {
  bool ok = false;
  Pose T = Pose::Identity();  // table → model
  float overlap = 0, rms = 0, free_space = 0;
  int hypotheses = 0;
  float best_rejected_overlap = -1, best_rejected_fs = 0;  // the best pose the free-space test refused
};

// A fused view as finish() places it.
struct PlacedView {
  const PointSet* points;  // table frame
  Pose T, T_sequential;    // table → model: now, and as first aligned
  int frame, rest;
  bool deferred;
};

}  // namespace

const char* to_string(ScanFrameStatus s) {
  switch (s) {
    case ScanFrameStatus::first: return "first";
    case ScanFrameStatus::tracked: return "tracked";
    case ScanFrameStatus::relocated: return "relocated";
    case ScanFrameStatus::no_object: return "no_object";
    case ScanFrameStatus::on_border: return "on_border";
    case ScanFrameStatus::several_objects: return "several_objects";
    case ScanFrameStatus::not_aligned: return "not_aligned";
    case ScanFrameStatus::deferred: return "deferred";
  }
  return "?";
}

struct Scanner::Impl {
  CameraModel camera;
  Pose T_table_camera, T_camera_table;
  ScanConfig cfg;
  PreprocessConfig pre_cfg;
  std::vector<Eigen::Vector3f> rays;
  PreprocessScratch scratch;
  CellMap cells;
  Indexed model;               // cell means and normals, rebuilt after each fused frame
  Pose T_last = Pose::Identity();  // table → model of the last fused frame
  int frames = 0, views = 0, relocations = 0;
  std::map<ScanFrameStatus, int> skipped;

  // Every fused frame (table frame points and normals, its pose and rest) and the depth image
  // of each rest's first frame (the global pass's free-space test).
  struct View {
    PointSet points;
    Pose T = Pose::Identity();
    int frame = 0, rest = 0;
  };
  std::vector<View> fused_views;
  std::vector<DepthImage> rest_depth;
  // Deferred frames: points, depth image, frame, deferred rest.
  struct Deferred {
    PointSet points;
    DepthImage depth;
    int frame = 0, rest = 0;
    std::string reason;
  };
  std::vector<Deferred> deferred;
  int deferred_rests = 0, deferred_total = 0;
  // The previous frame's view (table frame), to tell whether the object moved, and what became of it.
  Indexed prev_view;
  enum class Last { none, fused, deferred } last = Last::none;

  void fuse(const PointSet& view, const Pose& T, const DepthImage& depth, bool new_rest) {
    add_to_cells(cells, view, T, frames, cfg.voxel);
    cells_to_model(cells, model);
    if (new_rest || rest_depth.empty()) rest_depth.push_back(depth);
    fused_views.push_back({view, T, frames, static_cast<int>(rest_depth.size()) - 1});
  }

  // Share of the model's points (at T_table_model) that the camera should have seen in front of
  // what it saw, or below the table, among those in the image.
  float free_space(const DepthImage& depth, const Pose& T_table_model, const std::vector<Eigen::Vector3f>& model_pts) const {
    int in_view = 0, violations = 0;
    for (const auto& m : model_pts) {
      const Eigen::Vector3f pt = T_table_model * m;
      if (pt.z() < -cfg.free_space_margin) {
        ++in_view, ++violations;
        continue;
      }
      const Eigen::Vector3f pc = T_camera_table * pt;
      if (!(pc.z() > 0)) continue;
      const auto uv = camera.project(pc.cast<double>());
      if (!uv) continue;
      const int u = static_cast<int>(std::lround(uv->x())), v = static_cast<int>(std::lround(uv->y()));
      if (u < 0 || v < 0 || u >= depth.width || v >= depth.height) continue;
      // The nearest surface seen around the pixel: a model point beside a silhouette that rounds
      // onto a table pixel is not free space seen through.
      float d = std::numeric_limits<float>::infinity();
      for (int dv = -1; dv <= 1; ++dv)
        for (int du = -1; du <= 1; ++du)
          if (depth.contains(u + du, v + dv) && depth.at(u + du, v + dv) > 0) d = std::min(d, depth.at(u + du, v + dv));
      if (!std::isfinite(d)) continue;
      ++in_view;
      if (pc.z() < d - cfg.free_space_margin) ++violations;
    }
    return in_view ? static_cast<float>(violations) / static_cast<float>(in_view) : 0.0f;
  }

  // The search over hypotheses (the model turned about the vertical and laid on each side of its
  // principal frame, seated on the table), the best refined; `T_alt` (the last pose's alignment)
  // competes too. ok when a pose passes the free-space test with at least `min_overlap`.
  Search search(const PointSet& view, const std::vector<Eigen::Vector3f>& icp_pts, const DepthImage& depth, const Indexed& m,
                const std::vector<Eigen::Vector3f>& model_sub, const Pose& T_alt, float min_overlap) const {
    struct Hyp {
      Pose T;  // table → model
      float score;
    };
    std::vector<Hyp> hyps;
    // The model's principal yaw (top view).
    Eigen::Vector2f mean = Eigen::Vector2f::Zero();
    for (const auto& p : model_sub) mean += p.head<2>();
    mean /= static_cast<float>(model_sub.size());
    Eigen::Matrix2f C = Eigen::Matrix2f::Zero();
    for (const auto& p : model_sub) {
      const Eigen::Vector2f d = p.head<2>() - mean;
      C += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2f> es(C);
    const Eigen::Vector2f major = es.eigenvectors().col(1);
    const float theta = std::atan2(major.y(), major.x());
    const Eigen::Matrix3f Rp = Eigen::AngleAxisf(theta, Eigen::Vector3f::UnitZ()).toRotationMatrix();
    std::vector<Eigen::Matrix3f> sides = {Eigen::Matrix3f::Identity()};
    if (cfg.search_sides) {
      const float h = kPi / 2;
      for (const auto& aa : {Eigen::AngleAxisf(h, Eigen::Vector3f::UnitX()), Eigen::AngleAxisf(-h, Eigen::Vector3f::UnitX()),
                             Eigen::AngleAxisf(h, Eigen::Vector3f::UnitY()), Eigen::AngleAxisf(-h, Eigen::Vector3f::UnitY()),
                             Eigen::AngleAxisf(2 * h, Eigen::Vector3f::UnitX())})
        sides.push_back(Rp * aa.toRotationMatrix() * Rp.transpose());
    }
    Eigen::Vector2f vmin = Eigen::Vector2f::Constant(1e9f), vmax = -vmin;
    for (const auto& p : view.points) vmin = vmin.cwiseMin(p.head<2>()), vmax = vmax.cwiseMax(p.head<2>());
    const Eigen::Vector2f vcentre = (vmin + vmax) / 2;
    const std::vector<Eigen::Vector3f> coarse = thin(view.points, cfg.search_points);
    const int steps = std::max(1, cfg.yaw_steps);
    for (const auto& S : sides) {
      for (int k = 0; k < steps; ++k) {
        const Eigen::Matrix3f R = Eigen::AngleAxisf(static_cast<float>(2 * kPiD * k / steps), Eigen::Vector3f::UnitZ()).toRotationMatrix() * S;
        // Seat the turned model on the table, its top-view box centred on the view's.
        Eigen::Vector3f mn = Eigen::Vector3f::Constant(1e9f), mx = -mn;
        std::vector<float> zs;
        for (const auto& p : model_sub) {
          const Eigen::Vector3f q = R * p;
          mn = mn.cwiseMin(q), mx = mx.cwiseMax(q);
          zs.push_back(q.z());
        }
        std::nth_element(zs.begin(), zs.begin() + static_cast<std::ptrdiff_t>(zs.size() / 100), zs.end());
        Pose T_table_model = Pose::Identity();
        T_table_model.linear() = R;
        T_table_model.translation() << vcentre - (mn.head<2>() + mx.head<2>()) / 2, -zs[zs.size() / 100];
        Pose Th = T_table_model.inverse();
        icp(coarse, m, Th, cfg.search_cutoffs, cfg.search_iterations);
        hyps.push_back({Th, overlap(coarse, m, Th, cfg.search_cutoffs.empty() ? 0.008f : cfg.search_cutoffs.back()).first});
      }
    }
    Search out;
    out.hypotheses = static_cast<int>(hyps.size()) + 1;
    std::sort(hyps.begin(), hyps.end(), [](const Hyp& a, const Hyp& b) { return a.score > b.score; });
    hyps.resize(std::min(hyps.size(), static_cast<size_t>(std::max(1, cfg.refine_best))));
    hyps.push_back({T_alt, 0});
    float best = -1e9f;
    for (auto& h : hyps) {
      Pose Th = h.T;
      icp(icp_pts, m, Th, cfg.track_cutoffs, cfg.track_iterations);
      const auto [sh, r] = overlap(icp_pts, m, Th, cfg.inlier_distance);
      const float fs = free_space(depth, Th.inverse(), model_sub);
      if (fs > cfg.max_free_space) {
        if (sh > out.best_rejected_overlap) out.best_rejected_overlap = sh, out.best_rejected_fs = fs;
        continue;
      }
      const float score = sh - 2 * fs;
      if (score > best) best = score, out.T = Th, out.overlap = sh, out.rms = r, out.free_space = fs;
    }
    out.ok = best > -1e8f && out.overlap >= min_overlap;
    return out;
  }

  std::string search_failure(const Search& r, float min_overlap) const {
    char buf[240];
    if (r.best_rejected_overlap >= 0 && r.overlap <= 0)
      std::snprintf(buf, sizeof buf,
                    "no pose explains the view: the best overlap, %.0f %%, puts %.0f %% of the model where the camera saw free space",
                    100.0 * std::max(0.0f, r.best_rejected_overlap), 100.0 * r.best_rejected_fs);
    else
      std::snprintf(buf, sizeof buf, "no pose explains the view: best overlap %.0f %% (need %.0f %%)", 100.0 * std::max(0.0f, r.overlap),
                    100.0 * min_overlap);
    return buf;
  }

  // The global re-alignment: rounds in which each rest (but the first, which defines the model
  // frame) is aligned, all its frames together, to the model fused from all other rests; a
  // correction is kept when it is a refinement (at most global_max_rotation_deg and
  // global_max_shift at the rest's centroid), does not lower the rest's overlap with the others by
  // more than 2 points, and passes the free-space test against the rest's first depth image.
  // Returns the number of corrections kept.
  int global_pass(std::vector<PlacedView>& vs, const std::vector<const DepthImage*>& rest_depths) const {
    const int nrest = static_cast<int>(rest_depths.size());
    if (nrest < 2 || cfg.global_rounds <= 0) return 0;
    const float max_rot = cfg.global_max_rotation_deg * kDeg;
    int kept = 0;
    for (int round = 0; round < cfg.global_rounds; ++round) {
      float largest = 0;  // metres, the largest move of a rest's points this round (rotation at 5 cm and shift)
      for (int r = 1; r < nrest; ++r) {
        CellMap others;
        int members = 0;
        for (const auto& v : vs) {
          if (v.rest != r) add_to_cells(others, *v.points, v.T, v.frame, cfg.voxel);
          else ++members;
        }
        if (!members || others.size() < 16) continue;
        Indexed m;
        cells_to_model(others, m);
        std::vector<Eigen::Vector3f> q;  // the rest's points in the model frame
        Pose T_first = Pose::Identity();
        bool have_first = false;
        const int per = std::max(1, cfg.max_icp_points / members);
        for (const auto& v : vs) {
          if (v.rest != r) continue;
          if (!have_first) T_first = v.T, have_first = true;
          for (const auto& p : thin(v.points->points, per)) q.push_back(v.T * p);
        }
        Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
        for (const auto& p : q) centroid += p;
        centroid /= static_cast<float>(q.size());
        const float before = overlap(q, m, Pose::Identity(), cfg.inlier_distance).first;
        Pose D = Pose::Identity();
        icp(q, m, D, cfg.global_cutoffs, cfg.global_iterations);
        const float rot = Eigen::AngleAxisf(D.linear()).angle();
        const float shift = (D * centroid - centroid).norm();
        if (rot > max_rot || shift > cfg.global_max_shift) continue;
        if (overlap(q, m, D, cfg.inlier_distance).first < before - 0.02f) continue;
        if (free_space(*rest_depths[static_cast<size_t>(r)], (D * T_first).inverse(), thin(m.points, 3000)) > cfg.max_free_space) continue;
        for (auto& v : vs)
          if (v.rest == r) v.T = D * v.T;
        ++kept;
        largest = std::max(largest, shift + 0.05f * rot);
      }
      if (largest < 1e-4f) break;  // under 0.1 mm: converged
    }
    return kept;
  }
};
Scanner::Scanner(const CameraModel& camera, const Pose& T_table_camera, ScanConfig cfg) : impl_(std::make_unique<Impl>()) {
  if (camera.width <= 0 || camera.height <= 0) throw InputError("Scanner", "the camera has no pixels");
  if (!(cfg.voxel > 0)) throw InputError("Scanner", "voxel size must be > 0, got " + std::to_string(cfg.voxel));
  Impl& s = *impl_;
  s.camera = camera;
  s.T_table_camera = T_table_camera;
  s.T_camera_table = T_table_camera.inverse();
  s.cfg = std::move(cfg);
  if (s.cfg.preprocess) {
    s.pre_cfg = *s.cfg.preprocess;
  } else {
    SensorScale scale;
    scale.depth_m = std::max(0.1f, T_table_camera.translation().z());
    scale.pixel_m = scale.depth_m / static_cast<float>(std::max(1.0, camera.fx));
    scale.noise_sigma_m = s.cfg.noise_sigma_m;
    s.pre_cfg = scaled_preprocess_config(scale);
  }
  s.rays = pixel_rays(camera);
}

Scanner::~Scanner() = default;
Scanner::Scanner(Scanner&&) noexcept = default;
Scanner& Scanner::operator=(Scanner&&) noexcept = default;
int Scanner::views() const { return impl_->views; }
int Scanner::frames() const { return impl_->frames; }

ScanFrameResult Scanner::add_frame(const DepthImage& depth) {
  Impl& s = *impl_;
  const auto t0 = std::chrono::steady_clock::now();
  if (depth.width != s.camera.width || depth.height != s.camera.height)
    throw InputError("Scanner::add_frame", "depth image " + std::to_string(depth.width) + "x" + std::to_string(depth.height) +
                                               ", the camera's is " + std::to_string(s.camera.width) + "x" + std::to_string(s.camera.height));
  ScanFrameResult res;
  auto done = [&](ScanFrameResult& r) -> ScanFrameResult {
    r.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!r.fused()) ++s.skipped[r.status];
    ++s.frames;
    return r;
  };
  const PreprocessResult pre = preprocess(depth, s.rays, s.T_table_camera, s.pre_cfg, s.scratch);
  std::vector<const Cluster*> objects;
  int bodies = 0;
  int noise = 0;
  for (const auto& c : pre.clusters) {
    if (c.touches_border) ++bodies;
    else if (static_cast<int>(c.points_table.size()) < s.cfg.min_object_points) ++noise;
    else objects.push_back(&c);
  }
  if (objects.empty()) {
    res.status = bodies ? ScanFrameStatus::on_border : ScanFrameStatus::no_object;
    res.reason = bodies ? "the only cluster" + std::string(bodies > 1 ? "s reach" : " reaches") +
                              " the image border (an arm, or the object partly out of view): keep the object inside the view, hands off"
                        : noise ? "no object on the table (only clusters below " + std::to_string(s.cfg.min_object_points) + " points: noise)"
                                : "no object on the table (nothing above it)";
    return done(res);
  }
  // Steep edges and the parts of an object lying on its side (a wheel) can come out as small
  // clusters of their own: those near the largest cluster are its parts, the others are dropped;
  // a second large cluster is a second object.
  std::sort(objects.begin(), objects.end(), [](const Cluster* a, const Cluster* b) { return a->points_table.size() > b->points_table.size(); });
  std::vector<Eigen::Vector3f> parts;
  {
    std::vector<const Cluster*> large = {objects[0]};
    const Aabb& box = objects[0]->bounds_table;
    for (size_t k = 1; k < objects.size(); ++k) {
      const Cluster& c = *objects[k];
      if (static_cast<float>(c.points_table.size()) >= s.cfg.second_object_share * static_cast<float>(objects[0]->points_table.size())) {
        large.push_back(&c);
        continue;
      }
      const Eigen::Vector3f gap = (c.bounds_table.min - box.max).cwiseMax(box.min - c.bounds_table.max).cwiseMax(0.0f);
      if (gap.norm() <= s.cfg.part_distance) parts.insert(parts.end(), c.points_table.begin(), c.points_table.end());
    }
    objects = large;
  }
  if (objects.size() > 1) {
    res.status = ScanFrameStatus::several_objects;
    res.reason = std::to_string(objects.size()) + " clusters off the image border (";
    for (size_t k = 0; k < objects.size(); ++k) res.reason += (k ? ", " : "") + std::to_string(objects[k]->points_table.size());
    res.reason += " points): scan one object on an otherwise empty table";
    return done(res);
  }
  const Cluster& obj = *objects[0];
  res.points = static_cast<int>(obj.points_table.size() + parts.size());

  PointSet view;
  view.points = obj.points_table;
  view.points.insert(view.points.end(), parts.begin(), parts.end());
  NormalEstimationConfig ncfg;
  ncfg.neighbours = s.cfg.view_neighbours;
  ncfg.project_to_plane = true;
  ncfg.viewpoint = s.T_table_camera.translation();
  try {
    estimate_normals(view, ncfg);
  } catch (const std::invalid_argument& e) {
    res.status = ScanFrameStatus::no_object;
    res.reason = std::string("the object's cluster is too small: ") + e.what();
    return done(res);
  }

  // Did the object move since the previous view? Both in the table frame, no alignment: the same
  // rest when they coincide.
  const Impl::Last last = s.last;
  bool still = false;
  if (last != Impl::Last::none && !s.prev_view.points.empty())
    still = overlap(thin(view.points, s.cfg.search_points), s.prev_view, Pose::Identity(), s.cfg.inlier_distance).first >= s.cfg.still_share;
  s.prev_view.points = view.points;
  s.prev_view.build();

  auto fused = [&](ScanFrameStatus status, const Pose& T, bool new_rest) {
    res.status = status;
    res.T_model_table = T;
    s.T_last = T;
    s.fuse(view, T, depth, new_rest);
    ++s.views;
    s.last = Impl::Last::fused;
    return done(res);
  };
  // No pose explains the view (yet): deferred to finish(), or skipped when deferral is off or full.
  auto defer = [&](const std::string& why, bool new_rest) {
    if (!s.cfg.defer || static_cast<int>(s.deferred.size()) >= s.cfg.max_deferred_frames) {
      res.status = ScanFrameStatus::not_aligned;
      res.reason = why + (s.cfg.defer ? " (and " + std::to_string(s.cfg.max_deferred_frames) + " frames are deferred already)" : "") +
                   "; turn the object less between views";
      s.last = Impl::Last::none;
      return done(res);
    }
    res.status = ScanFrameStatus::deferred;
    res.reason = why + "; deferred: retried at the end against the model of all other views";
    if (new_rest) ++s.deferred_rests;
    s.deferred.push_back({view, depth, s.frames, s.deferred_rests - 1, why});
    ++s.deferred_total;
    s.last = Impl::Last::deferred;
    return done(res);
  };

  if (s.views == 0) {
    res.overlap = 1;
    return fused(ScanFrameStatus::first, Pose::Identity(), true);
  }
  // The object lies as in the deferred frame before: deferred with it, no search.
  if (last == Impl::Last::deferred && still) return defer(s.deferred.back().reason, false);

  const std::vector<Eigen::Vector3f> icp_pts = thin(view.points, s.cfg.max_icp_points);
  // 1. From the last pose.
  Pose T = s.T_last;
  icp(icp_pts, s.model, T, s.cfg.track_cutoffs, s.cfg.track_iterations);
  auto [share, rms] = overlap(icp_pts, s.model, T, s.cfg.inlier_distance);
  const std::vector<Eigen::Vector3f> model_sub = thin(s.model.points, 3000);
  if (share >= s.cfg.keep_share) {
    res.free_space = s.free_space(depth, T.inverse(), model_sub);
    if (res.free_space <= s.cfg.max_free_space) {
      res.overlap = share, res.rms = rms;
      return fused(ScanFrameStatus::tracked, T, !(still && last == Impl::Last::fused));
    }
  }

  // 2. Search: the model turned about the vertical and laid on each side of its principal frame.
  const Search r = s.search(view, icp_pts, depth, s.model, model_sub, T, s.cfg.min_overlap);
  res.hypotheses = r.hypotheses;
  res.overlap = r.overlap, res.rms = r.rms, res.free_space = r.free_space;
  if (!r.ok) return defer(s.search_failure(r, s.cfg.min_overlap), true);
  ++s.relocations;
  return fused(ScanFrameStatus::relocated, r.T, true);
}

ScanFrameResult Scanner::evaluate(const DepthImage& depth, const Pose& T_model_table, bool refine) const {
  const Impl& s = *impl_;
  ScanFrameResult res;
  res.T_model_table = T_model_table;
  if (s.views == 0 || depth.width != s.camera.width || depth.height != s.camera.height) return res;
  PreprocessScratch scratch;
  const PreprocessResult pre = preprocess(depth, s.rays, s.T_table_camera, s.pre_cfg, scratch);
  const Cluster* best = nullptr;
  for (const auto& c : pre.clusters)
    if (!c.touches_border && (!best || c.points_table.size() > best->points_table.size())) best = &c;
  if (!best) return res;
  const std::vector<Eigen::Vector3f> pts = thin(best->points_table, s.cfg.max_icp_points);
  res.points = static_cast<int>(best->points_table.size());
  Pose T = T_model_table;
  if (refine) icp(pts, s.model, T, s.cfg.track_cutoffs, s.cfg.track_iterations);
  const auto [sh, r] = overlap(pts, s.model, T, s.cfg.inlier_distance);
  res.overlap = sh, res.rms = r, res.T_model_table = T;
  res.free_space = s.free_space(depth, T.inverse(), thin(s.model.points, 3000));
  return res;
}

ScanResult Scanner::finish() const {
  const Impl& s = *impl_;
  if (s.views < s.cfg.min_views) {
    std::string why;
    for (const auto& [st, n] : s.skipped) why += (why.empty() ? "" : ", ") + std::to_string(n) + " " + to_string(st);
    throw InputError("scan", "too few views: " + std::to_string(s.views) + " of " + std::to_string(s.frames) + " frames fused, need " +
                                 std::to_string(s.cfg.min_views) + (why.empty() ? "" : " (skipped: " + why + ")"));
  }
  ScanResult out;
  out.relocations = s.relocations;
  out.frames = s.frames;
  out.deferred = s.deferred_total;
  std::vector<PlacedView> vs;
  for (const auto& v : s.fused_views) vs.push_back({&v.points, v.T, v.T, v.frame, v.rest, false});
  std::vector<const DepthImage*> rest_depths;
  for (const auto& d : s.rest_depth) rest_depths.push_back(&d);

  // 5. Global re-alignment.
  out.global_corrections = s.global_pass(vs, rest_depths);

  // 6. The deferred rests against the model of all views so far.
  if (!s.deferred.empty()) {
    CellMap cells;
    for (const auto& v : vs) add_to_cells(cells, *v.points, v.T, v.frame, s.cfg.voxel);
    Indexed m;
    cells_to_model(cells, m);
    for (size_t k = 0; k < s.deferred.size();) {
      size_t e = k;
      while (e < s.deferred.size() && s.deferred[e].rest == s.deferred[k].rest) ++e;
      const auto& d = s.deferred[k];
      const std::vector<Eigen::Vector3f> model_sub = thin(m.points, 3000);
      const Search r = s.search(d.points, thin(d.points.points, s.cfg.max_icp_points), d.depth, m, model_sub, vs.back().T, s.cfg.retry_min_overlap);
      if (!r.ok) {
        out.deferred_reason += (out.deferred_reason.empty() ? "" : "; ") + std::string("frame ") + std::to_string(d.frame) + " (and " +
                               std::to_string(e - k - 1) + " like it): " + s.search_failure(r, s.cfg.retry_min_overlap);
        k = e;
        continue;
      }
      const int rest = static_cast<int>(rest_depths.size());
      rest_depths.push_back(&d.depth);
      ++out.relocations;
      for (size_t i = k; i < e; ++i) {
        Pose T = r.T;
        const std::vector<Eigen::Vector3f> pts = thin(s.deferred[i].points.points, s.cfg.max_icp_points);
        if (i > k) {
          icp(pts, m, T, s.cfg.track_cutoffs, s.cfg.track_iterations);
          if (overlap(pts, m, T, s.cfg.inlier_distance).first < s.cfg.retry_min_overlap) continue;
        }
        vs.push_back({&s.deferred[i].points, T, T, s.deferred[i].frame, rest, true});
        add_to_cells(cells, s.deferred[i].points, T, s.deferred[i].frame, s.cfg.voxel);
        ++out.deferred_fused;
      }
      cells_to_model(cells, m);
      k = e;
    }
    if (out.deferred_fused) out.global_corrections += s.global_pass(vs, rest_depths);
  }
  out.views = static_cast<int>(vs.size());
  out.rests = static_cast<int>(rest_depths.size());
  std::sort(vs.begin(), vs.end(), [](const PlacedView& a, const PlacedView& b) { return a.frame < b.frame; });
  for (const auto& v : vs) out.view_poses.push_back({v.frame, v.rest, v.deferred, v.T_sequential, v.T});

  // 7. The final fusion at the re-aligned poses.
  CellMap all;
  for (const auto& v : vs) add_to_cells(all, *v.points, v.T, v.frame, s.cfg.voxel);
  out.cells = static_cast<int>(all.size());
  // Outliers: cells seen in too few frames, then cells with too few occupied neighbours.
  std::unordered_map<std::int64_t, const Cell*> kept;
  for (const auto& [k, c] : all)
    if (c.frames >= s.cfg.min_voxel_frames) kept.emplace(k, &c);
  std::vector<const Cell*> cells;
  for (const auto& [k, c] : kept) {
    int n = 0;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          if ((dx || dy || dz) && kept.count(CellKey::of(c->index + Eigen::Vector3i(dx, dy, dz)))) ++n;
    if (n >= s.cfg.min_voxel_neighbours) cells.push_back(c);
  }
  std::sort(cells.begin(), cells.end(), [](const Cell* a, const Cell* b) { return CellKey::of(a->index) < CellKey::of(b->index); });
  out.removed_outliers = out.cells - static_cast<int>(cells.size());
  if (cells.size() < static_cast<size_t>(s.cfg.final_neighbours) + 1)
    throw InputError("scan", "only " + std::to_string(cells.size()) + " cells left after outlier removal: the object was barely seen");

  PointSet cloud;
  std::vector<Eigen::Vector3f> seen;
  for (const Cell* c : cells) {
    cloud.points.push_back((c->sum_p / c->count).cast<float>());
    seen.push_back(c->sum_n.cast<float>());
  }
  NormalEstimationConfig ncfg;
  ncfg.neighbours = s.cfg.final_neighbours;
  ncfg.project_to_plane = false;  // the cells are already means of many views; keep edges sharp
  estimate_normals(cloud, ncfg);
  for (size_t i = 0; i < cloud.size(); ++i)
    if (cloud.normals[i].dot(seen[i]) < 0) cloud.normals[i] = -cloud.normals[i];
  Eigen::Vector2f c = Eigen::Vector2f::Zero();
  for (const auto& p : cloud.points) c += p.head<2>();
  c /= static_cast<float>(cloud.size());
  out.T_rest_model = Pose::Identity();
  out.T_rest_model.translation() << -c, 0;
  out.cloud = transformed(cloud, out.T_rest_model);
  out.cloud.width = static_cast<int>(out.cloud.size());
  out.cloud.height = 1;
  return out;
}

ScanComparison compare_scan(const std::vector<Eigen::Vector3f>& scan, const TriangleMesh& mesh, float sample_spacing, float coverage_radius,
                            float min_normal_z) {
  if (scan.empty()) throw std::invalid_argument("compare_scan: empty scan");
  SurfaceSamplingConfig sc;
  sc.spacing = sample_spacing;
  Indexed truth, scanned;
  const PointSet samples = sample_surface(mesh, sc);
  truth.points = samples.points;
  std::vector<char> counted(samples.size(), 1);
  for (size_t i = 0; i < samples.size() && samples.has_normals(); ++i) counted[i] = samples.normals[i].z() >= min_normal_z;
  if (truth.points.empty()) throw std::invalid_argument("compare_scan: the mesh has no surface");
  truth.build();
  scanned.points = scan;
  scanned.build();
  ScanComparison r;
  r.scan_points = static_cast<int>(scan.size());
  r.mesh_samples = static_cast<int>(truth.points.size());
  std::vector<float> acc;
  double sum = 0;
  for (const auto& p : scan) {
    acc.push_back(std::sqrt(truth.nearest(p).second));
    sum += acc.back();
  }
  r.accuracy = static_cast<float>(sum / static_cast<double>(acc.size()));
  std::nth_element(acc.begin(), acc.begin() + static_cast<std::ptrdiff_t>(acc.size() * 95 / 100), acc.end());
  r.accuracy_p95 = acc[acc.size() * 95 / 100];
  double sum2 = 0;
  int covered = 0, n = 0;
  for (size_t i = 0; i < truth.points.size(); ++i) {
    if (!counted[i]) continue;
    const float d = std::sqrt(scanned.nearest(truth.points[i]).second);
    sum2 += d;
    covered += d <= coverage_radius;
    ++n;
  }
  r.mesh_samples = n;
  r.completeness = n ? static_cast<float>(sum2 / n) : 0.0f;
  r.chamfer = (r.accuracy + r.completeness) / 2;
  r.coverage = n ? static_cast<float>(covered) / static_cast<float>(n) : 0.0f;
  return r;
}

}  // namespace flowput::perception
