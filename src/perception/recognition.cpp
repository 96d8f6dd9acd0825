#include "perception/recognition.hpp"
#include "core/angles.hpp"
#include "perception/point_sampling.hpp"
#include "perception/surface_distance.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <optional>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>

namespace flowput::perception {

namespace {

// Points bucketed in cubes of the query radius: a radius query looks at 27 buckets. The buckets
// are a dense grid over the points' bounds (offsets into one index array, built by counting: no
// allocation per bucket), or a hash map when that grid would be large (a cluster spanning the
// table).
class RadiusLookup {
 public:
  RadiusLookup(const std::vector<Eigen::Vector3f>& points, float radius) : points_(points), radius_(radius) {
    if (points.empty()) return;
    Eigen::Vector3i lo = Eigen::Vector3i::Constant(std::numeric_limits<int>::max()), hi = -lo;
    std::vector<Eigen::Vector3i> cells(points.size());
    for (size_t i = 0; i < points.size(); ++i) {
      cells[i] = cell3(points[i]);
      lo = lo.cwiseMin(cells[i]), hi = hi.cwiseMax(cells[i]);
    }
    const Eigen::Vector3i dims = hi - lo + Eigen::Vector3i::Ones();
    const double total = static_cast<double>(dims.x()) * dims.y() * dims.z();
    if (total > 4.0 * static_cast<double>(points.size()) + 65536.0) {
      for (size_t i = 0; i < points.size(); ++i) buckets_[cell_key(cells[i].x(), cells[i].y(), cells[i].z())].push_back(static_cast<int>(i));
      return;
    }
    dense_ = true;
    lo_ = lo, dims_ = dims;
    start_.assign(static_cast<size_t>(total) + 1, 0);
    for (const auto& c : cells) ++start_[flat(c) + 1];
    for (size_t k = 1; k < start_.size(); ++k) start_[k] += start_[k - 1];
    index_.resize(points.size());
    std::vector<int> fill(start_.begin(), start_.end() - 1);
    for (size_t i = 0; i < points.size(); ++i) index_[static_cast<size_t>(fill[flat(cells[i])]++)] = static_cast<int>(i);
  }
  bool any_within(const Eigen::Vector3f& q) const {
    const Eigen::Vector3i c = cell3(q);
    const float r2 = radius_ * radius_;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const Eigen::Vector3i b = c + Eigen::Vector3i(dx, dy, dz);
          if (dense_) {
            const Eigen::Vector3i r = b - lo_;
            if ((r.array() < 0).any() || (r.array() >= dims_.array()).any()) continue;
            const size_t f = flat(b);
            for (int k = start_[f]; k < start_[f + 1]; ++k)
              if ((points_[static_cast<size_t>(index_[static_cast<size_t>(k)])] - q).squaredNorm() <= r2) return true;
            continue;
          }
          const auto it = buckets_.find(cell_key(b.x(), b.y(), b.z()));
          if (it == buckets_.end()) continue;
          for (const int i : it->second)
            if ((points_[static_cast<size_t>(i)] - q).squaredNorm() <= r2) return true;
        }
    return false;
  }

 private:
  Eigen::Vector3i cell3(const Eigen::Vector3f& p) const { return {cell_of(p.x(), radius_), cell_of(p.y(), radius_), cell_of(p.z(), radius_)}; }
  size_t flat(const Eigen::Vector3i& c) const {
    const Eigen::Vector3i r = c - lo_;
    return (static_cast<size_t>(r.z()) * static_cast<size_t>(dims_.y()) + static_cast<size_t>(r.y())) * static_cast<size_t>(dims_.x()) +
           static_cast<size_t>(r.x());
  }
  const std::vector<Eigen::Vector3f>& points_;
  float radius_;
  bool dense_ = false;
  Eigen::Vector3i lo_ = Eigen::Vector3i::Zero(), dims_ = Eigen::Vector3i::Zero();
  std::vector<int> start_, index_;  // dense: bucket f holds index_[start_[f] .. start_[f + 1])
  std::unordered_map<std::uint64_t, std::vector<int>> buckets_;
};

float wrap_angle(float a) {
  a = std::fmod(a + kPi, 2 * kPi);
  if (a < 0) a += 2 * kPi;
  return a - kPi;
}

Eigen::Matrix2f rot2(float a) {
  Eigen::Matrix2f R;
  R << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
  return R;
}

// Width of a set of 2D points along direction `a`, cell size included.
float width_along(const std::vector<Eigen::Vector2f>& cells, float a, float cell) {
  const Eigen::Vector2f d(std::cos(a), std::sin(a));
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  for (const auto& c : cells) {
    const float s = c.dot(d);
    lo = std::min(lo, s);
    hi = std::max(hi, s);
  }
  return hi - lo + cell;
}

// Mean distance of the points (table frame) to the model surface at T_table_object, each
// truncated at `cap`. Near the surface (within two tracking samples) the distance is taken to the
// tangent plane of the nearest sample, so the 2 mm sampling of the model does not add a bias of
// its own; farther away it is the distance to the nearest sample.
float mean_distance(const std::vector<Eigen::Vector3f>& points, const ObjectModel& model, const Pose& T_table_object, float cap) {
  if (points.empty()) return cap;
  const Pose T_object_table = T_table_object.inverse();
  double sum = 0;
  for (const auto& p : points) {
    const Eigen::Vector3f o = T_object_table * p;
    const NearestResult nn = model.nearest(o);
    sum += nn.index >= 0 ? std::min(surface_distance(model, o, nn), cap) : cap;
  }
  return static_cast<float>(sum / static_cast<double>(points.size()));
}

// Mean point-to-point distance of the points (table frame) to the model's nearest sample at T,
// each truncated at `cap`.
// With `beat` (the cost to beat): stops as soon as the sum shows the mean cannot be below it and
// returns a value ≥ beat — the terms are ≥ 0, so the full mean would not be below it either, and
// the pattern search, which only asks "lower than the current cost?", decides the same.
float mean_point_distance(const std::vector<Eigen::Vector3f>& points, const ObjectModel& model, const Pose& T_table_object, float cap,
                          float beat = std::numeric_limits<float>::infinity()) {
  if (points.empty()) return cap;
  const Pose T_object_table = T_table_object.inverse();
  const double limit = static_cast<double>(beat) * static_cast<double>(points.size());
  double sum = 0;
  for (const auto& p : points) {
    // The model's distance grid (exact or the sample next to it; off the grid the k-d tree):
    // this runs up to refine_max_evaluations times per candidate.
    const NearestResult nn = model.nearest_fast(T_object_table * p);
    sum += nn.index < 0 ? cap : std::min(nn.distance, cap);
    if (sum >= limit) break;
  }
  return static_cast<float>(sum / static_cast<double>(points.size()));
}

// Mean truncated squared point-to-plane distance (metres²) of the points (table frame) to the
// model at T: min(d², cap²) with d to the tangent plane of the nearest sample within 4 mm, else to
// the sample. A squared cost tells the yaws of a nearly symmetric object apart better than a mean
// distance: its differences (bumps a millimetre high on part of the surface) add up over all
// points instead of drowning in the noise's |d|.
float mean_squared_distance(const std::vector<Eigen::Vector3f>& points, const ObjectModel& model, const Pose& T_table_object, float cap) {
  if (points.empty()) return cap * cap;
  const Pose T_object_table = T_table_object.inverse();
  double sum = 0;
  for (const auto& p : points) {
    const Eigen::Vector3f o = T_object_table * p;
    const NearestResult nn = model.nearest_fast(o);
    const float d = nn.index >= 0 ? std::min(surface_distance(model, o, nn), cap) : cap;
    sum += static_cast<double>(d) * d;
  }
  return static_cast<float>(sum / static_cast<double>(points.size()));
}

// Mean point-to-plane distance of the model's own tracking points, turned by `angle` about the
// vertical axis through `centre` (object frame), to the model: ≈ 0 when the turn maps the model
// onto itself. At most ~600 points (evenly strided).
float turned_distance(const ObjectModel& model, const Eigen::Vector2f& centre, float angle) {
  const PointSet& t = model.tracking();
  if (t.size() == 0) return 0;
  const size_t step = std::max<size_t>(1, t.size() / 600);
  const Eigen::Matrix2f R = rot2(angle);
  double sum = 0;
  int n = 0;
  for (size_t i = 0; i < t.size(); i += step) {
    Eigen::Vector3f q = t.points[i];
    q.head<2>() = centre + R * (q.head<2>() - centre);
    const NearestResult nn = model.nearest(q);
    if (nn.index < 0) continue;
    sum += surface_distance(model, q, nn);
    ++n;
  }
  return n ? static_cast<float>(sum / n) : 0.0f;
}

// Width (metres) of the values' 2nd to 98th percentile; 0 for fewer than 5 values.
float trimmed_width(std::vector<float>& v) {
  if (v.size() < 5) return 0;
  const auto lo = v.begin() + static_cast<std::ptrdiff_t>(0.02 * static_cast<double>(v.size() - 1));
  const auto hi = v.begin() + static_cast<std::ptrdiff_t>(0.98 * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), lo, v.end());
  const float a = *lo;
  std::nth_element(v.begin(), hi, v.end());
  return *hi - a;
}

// Widths along the object frame's directions `angle` and `angle` + π/2 of the points (object
// frame) at or above `min_z`.
Eigen::Vector2f upper_widths_of(const std::vector<Eigen::Vector3f>& points_object, float angle, float min_z) {
  const Eigen::Vector2f d0(std::cos(angle), std::sin(angle)), d1(-d0.y(), d0.x());
  std::vector<float> a, b;
  for (const auto& p : points_object)
    if (p.z() >= min_z) {
      a.push_back(p.head<2>().dot(d0));
      b.push_back(p.head<2>().dot(d1));
    }
  return {trimmed_width(a), trimmed_width(b)};
}

// Pattern search over x, y and yaw (about the model's origin) minimising mean_point_distance.
// Returns the refined pose; `cost` gets its cost.
Pose refine_point_to_point(const std::vector<Eigen::Vector3f>& points, const ObjectModel& model, const Pose& T0, const RecognitionConfig& cfg,
                           float& cost) {
  Pose T = T0;
  cost = mean_point_distance(points, model, T, cfg.distance_cap);
  float yaw_step = cfg.refine_yaw_step, xy_step = cfg.refine_xy_step;
  int evaluations = 1;
  while (yaw_step >= cfg.refine_min_yaw_step && evaluations < cfg.refine_max_evaluations) {
    bool improved = false;
    for (int dof = 0; dof < 3 && evaluations < cfg.refine_max_evaluations; ++dof)
      for (const float sign : {1.0f, -1.0f}) {
        Pose D = Pose::Identity();
        if (dof == 2) {
          // Rotate about the object's own vertical axis (its origin), not the table's.
          const Eigen::Vector3f c = T.translation();
          D = planar_pose(0, 0, 0, sign * yaw_step);
          D.translation() = c - D.linear() * c;
        } else {
          D.translation()[dof] = sign * xy_step;
        }
        const Pose Tn = D * T;
        const float cn = mean_point_distance(points, model, Tn, cfg.distance_cap, cost);
        ++evaluations;
        if (cn < cost) {
          cost = cn, T = Tn, improved = true;
          break;
        }
      }
    if (!improved) yaw_step *= 0.5f, xy_step *= 0.5f;
  }
  return T;
}

struct Candidate {
  int model = -1;
  Pose T_table_object = Pose::Identity();
  float score = 0;
  float coverage = 0;
  float point_cost = 0;  // mean point-to-point distance after refine_point_to_point (accepted model only)
  float squared_cost = 0;  // mean_squared_distance over the cluster's raw points (accepted model only)
  float base_yaw = 0;      // radians, table frame: the model's first candidate yaw (principal axes aligned, offset 0)
  float known = 1;         // share of the expected-visible points in view (not hidden), 0..1
};

std::string mm(float metres) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f mm", static_cast<double>(metres) * 1000.0);
  return buf;
}

std::string cm(float metres) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", static_cast<double>(metres) * 100.0);
  return buf;
}

std::string two_digits(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", static_cast<double>(v));
  return buf;
}

}  // namespace

Footprint compute_footprint(const std::vector<Eigen::Vector3f>& points, const TopViewConfig& cfg) {
  Footprint fp;
  std::unordered_set<std::uint64_t> seen;
  std::vector<Eigen::Vector2f> cells;
  std::vector<float> heights;
  for (const auto& p : points) {
    if (!(p.z() > cfg.min_height)) continue;
    heights.push_back(p.z());
    const int cx = cell_of(p.x(), cfg.cell), cy = cell_of(p.y(), cfg.cell);
    if (seen.insert(cell_key(cx, cy)).second)
      cells.emplace_back((static_cast<float>(cx) + 0.5f) * cfg.cell, (static_cast<float>(cy) + 0.5f) * cfg.cell);
  }
  fp.cells = static_cast<int>(cells.size());
  if (cells.empty()) return fp;
  // Depth edges leave flying pixels between an object and whatever is above it (a hand, an
  // occluder): the highest few per cent of a cluster are not its height.
  const auto q = heights.begin() + static_cast<std::ptrdiff_t>(0.98 * static_cast<double>(heights.size() - 1));
  std::nth_element(heights.begin(), q, heights.end());
  fp.height = *q;

  // Area-weighted (one vote per occupied cell, not per point): the camera samples the top more
  // densely than the sides, and the footprint should not depend on that.
  Eigen::Vector2f mean = Eigen::Vector2f::Zero();
  for (const auto& c : cells) mean += c;
  mean /= static_cast<float>(cells.size());
  Eigen::Matrix2f cov = Eigen::Matrix2f::Zero();
  for (auto& c : cells) {
    c -= mean;
    cov += c * c.transpose();
  }
  fp.center = mean;
  // §4.2: the principal axis of the top view; closed form of the 2×2 eigenvector.
  const float pca_angle = 0.5f * std::atan2(2 * cov(0, 1), cov(0, 0) - cov(1, 1));

  // Widths over directions (2° steps): roundness, and the direction of least width, which is a
  // side's normal for a square, whose principal axes PCA cannot tell apart.
  constexpr int kSteps = 90;
  float min_w = std::numeric_limits<float>::infinity(), max_w = 0, min_a = 0;
  for (int k = 0; k < kSteps; ++k) {
    const float a = kPi * static_cast<float>(k) / kSteps;
    const float w = width_along(cells, a, cfg.cell);
    if (w < min_w) {
      min_w = w;
      min_a = a;
    }
    max_w = std::max(max_w, w);
  }
  fp.roundness = min_w / max_w;
  fp.min_width = min_w, fp.max_width = max_w;

  const float major = width_along(cells, pca_angle, cfg.cell), minor = width_along(cells, pca_angle + kPi / 2, cfg.cell);
  fp.angle = pca_angle;
  fp.extents = {major, minor};
  if (major < minor) {  // cannot happen for a true covariance eigenvector, but widths are not variances
    fp.angle = pca_angle + kPi / 2;
    fp.extents = {minor, major};
  }
  if (fp.roundness >= cfg.round_ratio) {
    fp.shape = FootprintShape::round;
  } else if (fp.extents.y() >= cfg.square_ratio * fp.extents.x()) {
    fp.shape = FootprintShape::square;
    fp.angle = min_a;
    fp.extents = {width_along(cells, min_a, cfg.cell), width_along(cells, min_a + kPi / 2, cfg.cell)};
    if (fp.extents.x() < fp.extents.y()) std::swap(fp.extents.x(), fp.extents.y());
  }
  fp.angle = wrap_angle(fp.angle);
  return fp;
}

// ---- ModelDatabase ----

struct ModelDatabase::Entry {
  ObjectModel model;
  Footprint footprint;
  std::vector<float> yaws;
  std::vector<Eigen::Vector3f> visible;
  bool symmetric = false;   // any turn about the vertical axis maps it onto itself
  int symmetry_order = 1;   // turns by 2π / order map it onto itself (4: a square box, 2: a rectangular one, 1: none)
  Eigen::Vector2f upper_widths = Eigen::Vector2f::Zero();
  Eigen::Vector2f axis = Eigen::Vector2f::Zero();  // object frame: the vertical symmetry axis (centroid of the tracking samples' x, y)
};

ModelDatabase::ModelDatabase(const TopViewConfig& cfg) : cfg_(cfg) {}
ModelDatabase::~ModelDatabase() = default;
ModelDatabase::ModelDatabase(ModelDatabase&&) noexcept = default;
ModelDatabase& ModelDatabase::operator=(ModelDatabase&&) noexcept = default;

int ModelDatabase::add(ObjectModel model) {
  if (find(model.name()) >= 0) throw std::invalid_argument("ModelDatabase::add: a model named '" + model.name() + "' is already there");
  auto e = std::make_unique<Entry>(Entry{std::move(model), {}, {}, {}});
  const ObjectModel& m = e->model;
  e->footprint = compute_footprint(m.tracking().points, cfg_);

  // Rotational symmetry about the vertical axis through the top view's centre.
  const Eigen::Vector2f c = e->footprint.center;
  const float tol = cfg_.symmetry_tolerance;
  e->symmetric = std::max({turned_distance(m, c, 20 * kPi / 180), turned_distance(m, c, kPi / 4), turned_distance(m, c, kPi / 2),
                           turned_distance(m, c, 160 * kPi / 180)}) <= tol;
  for (const auto& p : m.tracking().points) e->axis += p.head<2>();
  if (m.tracking().size() > 0) e->axis /= static_cast<float>(m.tracking().size());
  if (e->symmetric) e->symmetry_order = 0;
  else if (turned_distance(m, c, kPi / 2) <= tol && turned_distance(m, c, kPi) <= tol) e->symmetry_order = 4;
  else if (turned_distance(m, c, kPi) <= tol) e->symmetry_order = 2;

  switch (e->footprint.shape) {
    case FootprintShape::rectangular: e->yaws = {0, kPi}; break;  // §4.2: α and α + 180°
    case FootprintShape::square:
      // A square box: its four yaws. A near-square footprint without the 4-fold symmetry (a
      // small blob): its least-width axis is noise; recognize() scans the yaw as for a round one.
      if (e->symmetry_order == 4) e->yaws = {0, kPi / 2, kPi, 3 * kPi / 2};
      break;
    case FootprintShape::round: break;  // recognize() scans RecognitionConfig::round_yaw_steps (one yaw if symmetric)
  }

  // Surface the camera should see: facing up, above the table cut, and with no other part of the
  // model above it (walk straight up and look for the model's surface; start 6 mm up so the
  // point's own surface, sloping at most 45°, is more than two samples away).
  // The same walk over every upward-facing point of the upper half gives the outline a camera
  // above sees (upper_widths): sampled by area seen from above, as a cluster's pixels are.
  const PointSet& surf = m.tracking();
  const float top = e->footprint.height;
  std::vector<Eigen::Vector3f> up, outline;
  for (size_t i = 0; i < surf.size(); ++i) {
    const Eigen::Vector3f& p = surf.points[i];
    const bool facing = surf.normals[i].z() >= cfg_.visible_normal_z && p.z() >= cfg_.min_height + 0.002f;
    const bool upper = surf.normals[i].z() > 0 && p.z() >= 0.5f * top;
    if (!facing && !upper) continue;
    bool covered = false;
    for (float h = 0.006f; p.z() + h <= top + 0.002f && !covered; h += 0.002f)
      covered = m.nearest(p + Eigen::Vector3f(0, 0, h)).distance < 0.0025f;
    if (covered) continue;
    if (facing) up.push_back(p);
    if (upper) outline.push_back(p);
  }
  e->visible = voxel_downsample(up, cfg_.visible_spacing);
  e->upper_widths = upper_widths_of(outline, e->footprint.angle, 0.5f * top);
  entries_.push_back(std::move(e));
  return static_cast<int>(entries_.size()) - 1;
}

const ObjectModel& ModelDatabase::model(size_t i) const { return entries_.at(i)->model; }
const Footprint& ModelDatabase::footprint(size_t i) const { return entries_.at(i)->footprint; }
const std::vector<float>& ModelDatabase::candidate_yaws(size_t i) const { return entries_.at(i)->yaws; }
const std::vector<Eigen::Vector3f>& ModelDatabase::visible_points(size_t i) const { return entries_.at(i)->visible; }
bool ModelDatabase::rotationally_symmetric(size_t i) const { return entries_.at(i)->symmetric; }
const Eigen::Vector2f& ModelDatabase::upper_widths(size_t i) const { return entries_.at(i)->upper_widths; }
int ModelDatabase::symmetry_order(size_t i) const { return entries_.at(i)->symmetry_order; }
const Eigen::Vector2f& ModelDatabase::symmetry_axis(size_t i) const { return entries_.at(i)->axis; }

namespace {
// A model with n-fold rotational symmetry (symmetry_order n ≥ 2: a box) has n equally good yaws;
// which one recognition's candidates end on is noise (the centred-frame ICP moved it: the held
// box of held_box came out half-turned, 180° from the scenario's truth, where main had reported
// the other). Report the one nearest the reference yaw — the model's first candidate, its
// principal axes on the cluster's, whose angle lies in (-90°, 90°] — turned about the model's
// symmetry axis, so that the same object at the same place always gets the same pose.
Pose canonical_yaw(const ModelDatabase& db, size_t model, const Pose& T_table_object, float reference_yaw) {
  const int order = db.symmetry_order(model);
  if (order < 2) return T_table_object;
  const float step = 2 * kPi / static_cast<float>(order);
  const float yaw = yaw_of(T_table_object);
  const float k = std::round(wrap_angle(reference_yaw - yaw) / step);
  if (k == 0) return T_table_object;
  const Eigen::Vector3f axis(db.symmetry_axis(model).x(), db.symmetry_axis(model).y(), 0);
  const Pose turn = Eigen::Translation3f(axis) * Eigen::AngleAxisf(k * step, Eigen::Vector3f::UnitZ()) * Eigen::Translation3f(-axis);
  return T_table_object * turn;
}
}  // namespace

int ModelDatabase::find(const std::string& name) const {
  for (size_t i = 0; i < entries_.size(); ++i)
    if (entries_[i]->model.name() == name) return static_cast<int>(i);
  return -1;
}

void ModelDatabase::warm_up() const {
  for (const auto& e : entries_) (void)e->model.nearest_fast(Eigen::Vector3f::Zero());
}

// ---- recognition ----

RecognitionResult recognize(const std::vector<Eigen::Vector3f>& cluster_table, const ModelDatabase& db, const RecognitionConfig& cfg,
                            const DepthView* view) {
  RecognitionResult res;
  if (cluster_table.empty()) {
    res.reason = "empty cluster";
    return res;
  }
  if (db.size() == 0) {
    res.reason = "no models in the database";
    return res;
  }
  {
    // Larger than every model, settled before its footprint (a width scan over all its top-view
    // cells: most of a keyboard's attempt, which the pipeline repeats every retry_rejected_after_s).
    // The footprint gate below passes model i only if the footprint's extents are within
    // Mx + t by My + t (t = extent_tolerance). The cell centres then lie in a rectangle of
    // (major − cell) × (minor − cell), so no two are farther apart than the diagonal
    // D_i = √((Mx + t)² + (My + t)²), and a point lies within cell / 2 of its cell's centre in x and y:
    // the points' x or y extent is at most D_i + cell. Past that for every model, no gate passes.
    const TopViewConfig& tv = db.top_view_config();
    float reach = 0;
    for (size_t i = 0; i < db.size(); ++i) {
      const Footprint& mf = db.footprint(i);
      reach = std::max(reach, std::hypot(mf.extents.x() + cfg.extent_tolerance, mf.extents.y() + cfg.extent_tolerance));
    }
    reach += tv.cell + 1e-4f;  // and a tenth of a millimetre for the rounding of the widths
    float x0 = std::numeric_limits<float>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
    for (const auto& p : cluster_table) {
      if (!(p.z() > tv.min_height)) continue;
      x0 = std::min(x0, p.x()), x1 = std::max(x1, p.x()), y0 = std::min(y0, p.y()), y1 = std::max(y1, p.y());
    }
    const float across = std::max(x1 - x0, y1 - y0);
    if (across > reach) {
      res.reason = "larger than every model (" + mm(across) + " across, every model's top view within " + mm(reach) + ")";
      return res;
    }
  }
  const Footprint cl = compute_footprint(cluster_table, db.top_view_config());
  const std::vector<Eigen::Vector3f> fine = voxel_downsample(cluster_table, cfg.score_voxel);
  if (cl.cells < 3 || fine.size() < 10) {
    res.reason = "too few points above the table (" + std::to_string(fine.size()) + " voxels of " + mm(cfg.score_voxel) + ")";
    return res;
  }
  // Something nearer the camera beside the cluster (RecognitionConfig::occlusion): the model's
  // unseen part may be under it. Searched as far as the largest model reaches.
  ClusterOcclusion occ;
  const bool use_view = cfg.occlusion.enabled && view && view->usable();
  if (use_view) {
    float largest = 0;
    for (size_t i = 0; i < db.size(); ++i) largest = std::max(largest, db.footprint(i).extents.norm());
    occ = find_occlusion(cluster_table, cl.center, *view, largest, cfg.occlusion);
  }
  const bool occluded = occ.occluded;
  res.occluded = occluded;
  const float min_area_ratio = occluded ? std::min(cfg.min_area_ratio, cfg.occlusion.min_area_ratio) : cfg.min_area_ratio;
  // What only candidates need (the coarse cloud, the ICP points, the coverage lookup) is built
  // when the first model passes the footprint gate: most clusters that match no model (a
  // keyboard, a pen, a hand's leftovers) are settled by their footprint alone.
  std::optional<RadiusLookup> lookup;
  // ICP runs in a frame centred on the cluster (a shift in x, y): align_icp turns about its
  // frame's origin and applies the translation as it is, so a large turn step — which the normal
  // equations allow where they are (nearly) singular, about a round object's own axis — moved an
  // object 30 cm from the table's origin by centimetres (a sphere's candidates ended 13 cm off).
  // About the cluster's own centre that turn is harmless.
  const Eigen::Vector3f shift(cl.center.x(), cl.center.y(), 0);
  const Pose to_local{Eigen::Translation3f(-shift)}, from_local{Eigen::Translation3f(shift)};
  std::vector<Eigen::Vector3f> coarse_icp_points, fine_icp_points;
  const auto prepare_candidates = [&] {
    if (lookup) return;
    lookup.emplace(cluster_table, cfg.coverage_radius);
    coarse_icp_points = thin(voxel_downsample(cluster_table, cfg.coarse_voxel), cfg.max_icp_points);
    fine_icp_points = thin(fine, cfg.max_icp_points);
    for (auto& p : coarse_icp_points) p -= shift;
    for (auto& p : fine_icp_points) p -= shift;
  };

  IcpConfig coarse_icp, fine_icp;
  coarse_icp.planar = fine_icp.planar = true;
  coarse_icp.max_iterations_per_stage = cfg.coarse_iterations;
  fine_icp.max_iterations_per_stage = cfg.fine_iterations;
  coarse_icp.converged_translation = cfg.coarse_converged;
  coarse_icp.converged_rotation = cfg.coarse_converged / 0.1f;
  coarse_icp.cutoffs = cfg.coarse_cutoffs;
  fine_icp.cutoffs = cfg.fine_cutoffs;
  if (cfg.icp_prior_yaw_sigma > 0 && cfg.icp_prior_translation_sigma > 0) {
    coarse_icp.use_prior = fine_icp.use_prior = true;
    coarse_icp.prior_yaw_sigma = fine_icp.prior_yaw_sigma = cfg.icp_prior_yaw_sigma;
    coarse_icp.prior_translation_sigma = fine_icp.prior_translation_sigma = cfg.icp_prior_translation_sigma;
  }

  // Coverage of model i at T: the share of its expected-visible points in view that a cluster
  // point explains; `known` gets the share in view. Without occlusion every point is in view.
  // A point the cluster explains was seen, whatever its pixel says (checked first). `hidden`:
  // the unexplained hidden points (object frame), when asked for.
  const auto coverage_at = [&](size_t i, const Pose& T, float& known, std::vector<Eigen::Vector3f>* hidden = nullptr) {
    const std::vector<Eigen::Vector3f>& vis = db.visible_points(i);
    int explained = 0, in_view = 0;
    for (const auto& q : vis) {
      const Eigen::Vector3f p = T * q;
      if (lookup->any_within(p)) {
        ++explained, ++in_view;
      } else if (!occluded || classify_point(*view, p, cfg.occlusion) == PointView::in_view) {
        ++in_view;
      } else if (hidden) {
        hidden->push_back(q);
      }
    }
    known = vis.empty() ? 0.0f : static_cast<float>(in_view) / static_cast<float>(vis.size());
    return in_view == 0 ? 0.0f : static_cast<float>(explained) / static_cast<float>(in_view);
  };
  const auto covered = [&](const Candidate& c) {
    return c.coverage >= cfg.min_coverage && c.known >= (occluded ? cfg.occlusion.min_known_share : 0.0f);
  };

  // The cluster's footprint with the least-width axis forced (for square models) and with the
  // principal axis forced (for rectangular ones): computed once, for the first model that needs it.
  std::optional<float> least_width_angle, principal_angle;
  std::vector<Candidate> cands;
  int gated_in = 0;  // models whose footprint matches the cluster's
  for (size_t i = 0; i < db.size(); ++i) {
    const Footprint& mf = db.footprint(i);
    // Gate: the model's top view must be able to hold the cluster (an occluded cluster is
    // smaller than its model, never larger); an occluded cluster may also be narrower than it
    // and cover less of it (RecognitionConfig::occlusion). An occluded cluster's principal axis
    // is not its model's (the half of a 16 x 10 cm map left by a cardboard measured 18.8 x 13.9
    // cm along its own axes, 23° off): it is held to the widths that do not depend on an axis.
    const bool too_wide = occluded ? cl.min_width > mf.min_width + cfg.extent_tolerance || cl.max_width > mf.max_width + cfg.extent_tolerance
                                   : cl.extents.x() > mf.extents.x() + cfg.extent_tolerance || cl.extents.y() > mf.extents.y() + cfg.extent_tolerance;
    if (too_wide || cl.height > mf.height + cfg.height_tolerance || cl.cells < min_area_ratio * static_cast<float>(mf.cells) ||
        (!occluded && (cl.extents.x() < cfg.min_extent_ratio * mf.extents.x() || cl.extents.y() < cfg.min_extent_ratio * mf.extents.y())) ||
        cl.cells > cfg.max_area_ratio * static_cast<float>(mf.cells))
      continue;
    ++gated_in;
    prepare_candidates();
    const ObjectModel& model = db.model(i);
    std::vector<float> yaws = db.candidate_yaws(i);
    float base = 0;
    if (db.rotationally_symmetric(i)) {
      yaws = {0};  // every yaw is the same fit
    } else if (yaws.empty()) {
      for (int k = 0; k < cfg.round_yaw_steps; ++k) yaws.push_back(2 * kPi * static_cast<float>(k) / static_cast<float>(cfg.round_yaw_steps));
    } else {
      // The cluster's axis measured the same way as the model's: the principal axis, or the
      // least-width direction for a square model.
      const Footprint& c = cl;
      float cluster_angle = c.angle;
      if (mf.shape == FootprintShape::square && c.shape != FootprintShape::square) {
        if (!least_width_angle) {
          TopViewConfig sq = db.top_view_config();
          sq.square_ratio = 0;  // force the least-width axis
          sq.round_ratio = 2;
          least_width_angle = compute_footprint(cluster_table, sq).angle;
        }
        cluster_angle = *least_width_angle;
      } else if (mf.shape == FootprintShape::rectangular && c.shape == FootprintShape::square) {
        if (!principal_angle) {
          TopViewConfig rect = db.top_view_config();
          rect.square_ratio = 2;  // force the principal axis
          rect.round_ratio = 2;
          principal_angle = compute_footprint(cluster_table, rect).angle;
        }
        cluster_angle = *principal_angle;
      }
      base = cluster_angle - mf.angle;
    }
    // One candidate: the model at yaw with its top-view centre at `at` (table frame), aligned
    // coarse to fine, its coverage and score.
    const auto try_pose = [&](float yaw, const Eigen::Vector2f& at) {
      const Eigen::Vector2f t = at - rot2(yaw) * mf.center;
      Pose T = planar_pose(t.x(), t.y(), 0, yaw);
      T = to_local * T;
      coarse_icp.T_prior = fine_icp.T_prior = T;
      const IcpResult rough = align_icp(coarse_icp_points, model, T, coarse_icp);
      if (rough.inlier_share < cfg.min_coarse_inliers) return;
      T = from_local * align_icp(fine_icp_points, model, rough.T_table_object, fine_icp).T_table_object;
      Candidate c;
      c.model = static_cast<int>(i);
      c.base_yaw = wrap_angle(base);
      c.T_table_object = T;
      // Coverage first (a few hundred radius queries): a candidate below min_coverage is never
      // accepted and its score is never looked at (the near-miss reason ranks such candidates by
      // coverage), so the score's k-d tree queries are spent on the well-covered ones only.
      c.coverage = coverage_at(i, T, c.known);
      c.score = covered(c) ? mean_distance(fine, model, T, cfg.distance_cap) : cfg.distance_cap;
      cands.push_back(c);
    };
    // Centre on centre, object base on the table (§4.2: centres of mass to the origin).
    for (const float offset : yaws) try_pose(wrap_angle(base + offset), cl.center);
    if (occluded && !db.rotationally_symmetric(i)) {
      // The cluster is the part of the model outside the occluder: its principal axis and centre
      // are not the model's. Every round_yaw_steps-th yaw, the model's centre moved from the
      // cluster's towards the occluder by half the model's width there that the cluster lacks
      // (its share of the model's top view, r, as if the occluder covered a band across it).
      const float r = std::min(1.0f, static_cast<float>(cl.cells) / static_cast<float>(std::max(1, mf.cells)));
      for (int k = 0; k < cfg.round_yaw_steps; ++k) {
        const float yaw = wrap_angle(2 * kPi * static_cast<float>(k) / static_cast<float>(cfg.round_yaw_steps));
        const float phi = std::atan2(occ.direction.y(), occ.direction.x()) - (yaw + mf.angle);
        const float width = std::abs(mf.extents.x() * std::cos(phi)) + std::abs(mf.extents.y() * std::sin(phi));
        try_pose(yaw, cl.center + occ.direction * (0.5f * width * (1 - r)));
      }
    } else if (occluded) {
      // A symmetric model's yaw is arbitrary: one shifted candidate.
      const float width = std::max(mf.extents.x(), mf.extents.y());
      const float r = std::min(1.0f, static_cast<float>(cl.cells) / static_cast<float>(std::max(1, mf.cells)));
      try_pose(wrap_angle(base), cl.center + occ.direction * (0.5f * width * (1 - r)));
    }
  }
  res.candidates = static_cast<int>(cands.size());
  if (cands.empty()) {
    res.reason = gated_in == 0 ? "no model's top view matches the cluster's (" + cm(cl.extents.x()) + " x " + cm(cl.extents.y()) +
                                     " cm, " + cm(cl.height) + " cm high)"
                               : "no candidate pose of the " + std::to_string(gated_in) +
                                     " models with a matching top view aligned (coarse ICP inliers below " +
                                     two_digits(cfg.min_coarse_inliers) + ")";
    return res;
  }

  const auto accepted = [&](const Candidate& c) { return c.score <= cfg.max_mean_distance && covered(c); };
  const Candidate* best = nullptr;
  for (const auto& c : cands)
    if (accepted(c) && (!best || c.score < best->score)) best = &c;
  if (!best) {
    // Say how close the nearest miss came: the lowest score among the well-covered candidates,
    // else the best-covered one.
    const Candidate* near = nullptr;
    for (const auto& c : cands)
      if (!near || covered(c) > covered(*near) ||
          (covered(c) == covered(*near) && (covered(c) ? c.score < near->score : c.coverage > near->coverage)))
        near = &c;
    // A candidate below min_coverage was not scored (above): score it for the message.
    const float near_score = covered(*near)
                                 ? near->score
                                 : mean_distance(fine, db.model(static_cast<size_t>(near->model)), near->T_table_object, cfg.distance_cap);
    res.reason = "no model fits; closest '" + db.model(static_cast<size_t>(near->model)).name() + "': mean distance " + mm(near_score) +
                 " (max " + mm(cfg.max_mean_distance) + "), coverage " + two_digits(near->coverage) + " (min " +
                 two_digits(cfg.min_coverage) + ")" +
                 (occluded ? ", " + two_digits(near->known) + " of the model in view (min " + two_digits(cfg.occlusion.min_known_share) + ")"
                           : std::string());
    return res;
  }

  // Refine the accepted model's accepted candidates point to point (the yaw of small objects)
  // and take the one with the lowest point-to-point cost; it must still pass score and coverage.
  if (cfg.refine_points > 0 && cfg.refine_max_evaluations > 1) {
    const std::vector<Eigen::Vector3f> raw = thin(cluster_table, cfg.refine_points);
    const ObjectModel& model = db.model(static_cast<size_t>(best->model));
    std::vector<Candidate*> refined;
    bool best_refined = false;
    const int best_model = best->model;
    const float best_score = best->score;
    for (Candidate& c : cands) {
      if (c.model != best_model || !accepted(c) || c.score > best_score + 2 * cfg.ambiguity_margin) continue;
      Candidate r = c;
      r.T_table_object = refine_point_to_point(raw, model, c.T_table_object, cfg, r.point_cost);
      r.coverage = coverage_at(static_cast<size_t>(best_model), r.T_table_object, r.known);
      if (!covered(r)) continue;  // not accepted, whatever its score
      r.score = mean_distance(fine, model, r.T_table_object, cfg.distance_cap);
      if (!accepted(r)) continue;
      best_refined = best_refined || &c == best;
      c = r;
      refined.push_back(&c);
    }
    const Candidate* chosen = best_refined ? best : nullptr;
    if (db.symmetry_order(static_cast<size_t>(best_model)) == 1) {
      // No yaw of this model is equivalent to another (a blob, a car): the candidates are
      // different answers, and the one that fits best over all the cluster's points wins, by
      // the squared cost, which tells a half-turned small blob from the right one (its bumps
      // are ≈ 1 mm, the size of the depth noise).
      const std::vector<Eigen::Vector3f> all = thin(cluster_table, cfg.discriminate_points);
      chosen = nullptr;
      for (Candidate* c : refined) {
        c->squared_cost = mean_squared_distance(all, model, c->T_table_object, cfg.discriminate_cap);
        if (!chosen || c->squared_cost < chosen->squared_cost) chosen = c;
      }
    } else {
      for (const Candidate* c : refined)
        if (!chosen || c->point_cost < chosen->point_cost - (chosen == best ? cfg.refine_switch_margin : 0.0f)) chosen = c;
    }
    if (chosen) best = chosen;
    // Outline check at the final pose.
    int far = 0;
    const Pose T_object_table = best->T_table_object.inverse();
    for (const auto& p : raw)
      if (model.nearest(T_object_table * p).distance > cfg.outlier_distance) ++far;
    res.outlier_share = raw.empty() ? 0.0f : static_cast<float>(far) / static_cast<float>(raw.size());
    if (res.outlier_share > cfg.max_outlier_share) {
      res.reason = "no model fits; closest '" + model.name() + "': " + two_digits(res.outlier_share) + " of the points farther than " +
                   mm(cfg.outlier_distance) + " from it (max " + two_digits(cfg.max_outlier_share) + ")";
      return res;
    }
  }

  // Aligned widths: the cluster's outline at the found pose against the model's.
  {
    const size_t bi = static_cast<size_t>(best->model);
    const Footprint& mf = db.footprint(bi);
    const Pose T_object_table = best->T_table_object.inverse();
    std::vector<Eigen::Vector3f> in_object;
    in_object.reserve(cluster_table.size());
    // Only points on the model's surface: flying pixels along the rim (mixed depths, off every
    // surface) widened a 3 × 2 cm box's cluster to 0.84 of the 3 × 3 cm model's width.
    const ObjectModel& bm = db.model(bi);
    std::vector<Eigen::Vector3f> all_object;
    all_object.reserve(cluster_table.size());
    for (const auto& p : cluster_table) {
      const Eigen::Vector3f o = T_object_table * p;
      all_object.push_back(o);
      if (bm.nearest_fast(o).distance <= cfg.aligned_surface_distance) in_object.push_back(o);
    }
    // Under an occluder the cluster lacks what is hidden: the model's hidden expected-visible
    // points stand in for it (what is missing in view still narrows the widths).
    if (occluded) {
      float known = 0;
      std::vector<Eigen::Vector3f> hidden;
      coverage_at(bi, best->T_table_object, known, &hidden);
      in_object.insert(in_object.end(), hidden.begin(), hidden.end());
    }
    const Eigen::Vector2f w = upper_widths_of(in_object, mf.angle, 0.5f * mf.height), mw = db.upper_widths(bi);
    const Eigen::Vector2f wa = upper_widths_of(all_object, mf.angle, 0.5f * mf.height);
    res.extent_ratio = std::min(mw.x() > 0 ? w.x() / mw.x() : 1.0f, mw.y() > 0 ? w.y() / mw.y() : 1.0f);
    res.extent_ratio_max = std::max(mw.x() > 0 ? wa.x() / mw.x() : 1.0f, mw.y() > 0 ? wa.y() / mw.y() : 1.0f);
    // An occluded cluster's widths at the found pose (all its upper points) may be shorter than
    // the model's, never wider: the visible 5 × 6 cm half of a covered 10 × 6 × 2 cm box passed
    // for the 5 × 5 × 2 cm model (the excess, split 5 mm to each side, is within the outline
    // check's outlier_distance).
    constexpr float kMaxOccludedWidthRatio = 1.12f;  // cluster / model width
    if (occluded && res.extent_ratio_max > kMaxOccludedWidthRatio) {
      res.reason = "no model fits; closest '" + db.model(bi).name() + "': the occluded cluster is " + two_digits(res.extent_ratio_max) +
                   " of its width at the found pose (max " + two_digits(kMaxOccludedWidthRatio) + ")";
      return res;
    }
    if (res.extent_ratio < cfg.min_aligned_extent_ratio) {
      res.reason = "no model fits; closest '" + db.model(bi).name() + "': the cluster is " + two_digits(res.extent_ratio) +
                   " of its width at the found pose (min " + two_digits(cfg.min_aligned_extent_ratio) + ")";
      return res;
    }
  }
  res.found = true;
  res.model = best->model;
  res.T_table_object = canonical_yaw(db, static_cast<size_t>(best->model), best->T_table_object, best->base_yaw);
  res.score = best->score;
  res.coverage = best->coverage;
  res.known_share = best->known;
  res.yaw_alternatives.push_back(yaw_of(res.T_table_object));
  for (const auto& c : cands) {
    if (c.model != best->model || !accepted(c) || c.score > best->score + cfg.ambiguity_margin) continue;
    const float yaw = yaw_of(c.T_table_object);
    const bool distinct = std::all_of(res.yaw_alternatives.begin(), res.yaw_alternatives.end(),
                                      [&](float y) { return std::abs(wrap_angle(yaw - y)) > cfg.distinct_yaw; });
    if (distinct) res.yaw_alternatives.push_back(yaw);
  }
  res.symmetric = db.rotationally_symmetric(static_cast<size_t>(best->model));
  res.ambiguous = res.symmetric || res.yaw_alternatives.size() > 1;
  return res;
}

}  // namespace flowput::perception
