#include "perception/object_model.hpp"

#include <cmath>
#include <mutex>
#include <nanoflann.hpp>
#include <stdexcept>

#include "io/surface_sampling.hpp"

namespace flowput::perception {

namespace {
// nanoflann's dataset concept over a PointSet.
struct CloudAdaptor {
  const PointSet* set;
  size_t kdtree_get_point_count() const { return set->points.size(); }
  float kdtree_get_pt(size_t i, size_t dim) const { return set->points[i][static_cast<int>(dim)]; }
  template <class Bbox>
  bool kdtree_get_bbox(Bbox&) const { return false; }
};
using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, CloudAdaptor>, CloudAdaptor, 3>;
}  // namespace

struct ObjectModel::Index {
  CloudAdaptor adaptor;
  KdTree tree;
  // The nearest-sample grid of nearest_fast(), built on first use or by ModelDatabase::warm_up()
  // (Perception's constructor: recognition's and tracking's ICP both query it; a single-frame
  // recognize_scene builds only the grids of models its clusters reach): per cell, the tracking
  // sample nearest to the cell's centre, -1 beyond grid_margin.
  std::once_flag grid_once;
  std::vector<std::int32_t> grid;
  static constexpr int kNeighbours = 8;
  std::vector<std::int32_t> neighbours;  // the kNeighbours samples nearest to each sample
  Eigen::Vector3f grid_min = Eigen::Vector3f::Zero();
  float cell = 0.002f, inv_cell = 500.0f;
  int nx = 0, ny = 0, nz = 0;

  explicit Index(const PointSet* set) : adaptor{set}, tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10)) {
    tree.buildIndex();
  }
  std::pair<size_t, float> knn(const float* p) const {
    size_t idx = 0;
    float d2 = 0;
    nanoflann::KNNResultSet<float> result(1);
    result.init(&idx, &d2);
    tree.findNeighbors(result, p, nanoflann::SearchParams(10));
    return {idx, d2};
  }
  void build_grid(const Aabb& bounds, float spacing, float margin) {
    cell = spacing;
    inv_cell = 1.0f / cell;
    grid_min = bounds.min.array() - margin;
    const Eigen::Vector3f extent = bounds.max.array() + margin - grid_min.array();
    nx = static_cast<int>(std::ceil(extent.x() * inv_cell));
    ny = static_cast<int>(std::ceil(extent.y() * inv_cell));
    nz = static_cast<int>(std::ceil(extent.z() * inv_cell));
    grid.assign(static_cast<size_t>(nx) * ny * nz, -1);
    const size_t n = adaptor.set->points.size();
    neighbours.assign(n * kNeighbours, 0);
    for (size_t i = 0; i < n; ++i) {
      size_t idx[kNeighbours + 1];
      float d2[kNeighbours + 1];
      nanoflann::KNNResultSet<float> result(kNeighbours + 1);
      result.init(idx, d2);
      tree.findNeighbors(result, adaptor.set->points[i].data(), nanoflann::SearchParams(10));
      const size_t found = result.size();
      for (int k = 0; k < kNeighbours; ++k)  // idx[0] is the sample itself
        neighbours[i * kNeighbours + static_cast<size_t>(k)] =
            static_cast<std::int32_t>(idx[std::min<size_t>(static_cast<size_t>(k) + 1, found - 1)]);
    }
    const float keep2 = (margin + cell) * (margin + cell);
    for (int z = 0; z < nz; ++z)
      for (int y = 0; y < ny; ++y)
        for (int x = 0; x < nx; ++x) {
          const Eigen::Vector3f c = grid_min + cell * Eigen::Vector3f(x + 0.5f, y + 0.5f, z + 0.5f);
          const auto [idx, d2] = knn(c.data());
          if (d2 <= keep2) grid[(static_cast<size_t>(z) * ny + y) * nx + x] = static_cast<std::int32_t>(idx);
        }
  }
};

ObjectModel::ObjectModel(std::string name, TriangleMesh mesh, const ObjectModelConfig& cfg)
    : name_(std::move(name)), mesh_(std::move(mesh)), cfg_(cfg) {
  if (mesh_.triangles.empty()) throw std::invalid_argument("ObjectModel '" + name_ + "': the mesh has no triangles");
  SurfaceSamplingConfig s;
  s.spacing = cfg.tracking_spacing;
  tracking_ = sample_surface(mesh_, s);
  s.spacing = cfg.fitness_spacing;
  fitness_ = sample_surface(mesh_, s);
  bounds_ = mesh_.bounds();
  index_ = std::make_unique<Index>(&tracking_);
}

ObjectModel::~ObjectModel() = default;
// The index holds a pointer to tracking_, whose vector buffer moves along with it; the adaptor's
// pointer must follow the PointSet object itself, so it is rebuilt on move.
ObjectModel::ObjectModel(ObjectModel&& o) noexcept
    : name_(std::move(o.name_)), mesh_(std::move(o.mesh_)), tracking_(std::move(o.tracking_)), fitness_(std::move(o.fitness_)),
      bounds_(o.bounds_), cfg_(o.cfg_), index_(std::move(o.index_)) {
  if (index_) index_->adaptor.set = &tracking_;
}
ObjectModel& ObjectModel::operator=(ObjectModel&& o) noexcept {
  name_ = std::move(o.name_);
  mesh_ = std::move(o.mesh_);
  tracking_ = std::move(o.tracking_);
  fitness_ = std::move(o.fitness_);
  bounds_ = o.bounds_;
  cfg_ = o.cfg_;
  index_ = std::move(o.index_);
  if (index_) index_->adaptor.set = &tracking_;
  return *this;
}

NearestResult ObjectModel::nearest(const Eigen::Vector3f& p) const {
  NearestResult r;
  if (tracking_.points.empty()) return r;
  const auto [idx, d2] = index_->knn(p.data());
  r.index = static_cast<int>(idx);
  r.distance = std::sqrt(d2);
  return r;
}

NearestResult ObjectModel::nearest_fast(const Eigen::Vector3f& p) const {
  if (tracking_.points.empty()) return {};
  Index& ix = *index_;
  std::call_once(ix.grid_once, [&] { ix.build_grid(bounds_, cfg_.tracking_spacing, cfg_.fast_margin); });
  const Eigen::Vector3f g = (p - ix.grid_min) * ix.inv_cell;
  const int x = static_cast<int>(g.x()), y = static_cast<int>(g.y()), z = static_cast<int>(g.z());
  if (g.x() >= 0 && g.y() >= 0 && g.z() >= 0 && x < ix.nx && y < ix.ny && z < ix.nz) {
    std::int32_t idx = ix.grid[(static_cast<size_t>(z) * ix.ny + y) * ix.nx + x];
    if (idx >= 0) {
      // Walk from the cell's sample to neighbouring samples while they are nearer to p.
      float best = (tracking_.points[static_cast<size_t>(idx)] - p).squaredNorm();
      for (int step = 0; step < 6; ++step) {
        const std::int32_t* nb = &ix.neighbours[static_cast<size_t>(idx) * Index::kNeighbours];
        std::int32_t next = idx;
        for (int k = 0; k < Index::kNeighbours; ++k) {
          const float d2 = (tracking_.points[static_cast<size_t>(nb[k])] - p).squaredNorm();
          if (d2 < best) best = d2, next = nb[k];
        }
        if (next == idx) break;
        idx = next;
      }
      return {idx, std::sqrt(best)};
    }
  }
  return nearest(p);
}

int ObjectModel::grid_sample(const Eigen::Vector3f& p) const {
  if (tracking_.points.empty()) return -1;
  Index& ix = *index_;
  std::call_once(ix.grid_once, [&] { ix.build_grid(bounds_, cfg_.tracking_spacing, cfg_.fast_margin); });
  const Eigen::Vector3f g = (p - ix.grid_min) * ix.inv_cell;
  if (!(g.x() >= 0 && g.y() >= 0 && g.z() >= 0)) return -1;
  const int x = static_cast<int>(g.x()), y = static_cast<int>(g.y()), z = static_cast<int>(g.z());
  if (x >= ix.nx || y >= ix.ny || z >= ix.nz) return -1;
  return ix.grid[(static_cast<size_t>(z) * ix.ny + y) * ix.nx + x];
}

}  // namespace flowput::perception
