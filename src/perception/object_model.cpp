#include "perception/object_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <nanoflann.hpp>
#include <stdexcept>
#include <string>

#include "io/surface_sampling.hpp"

namespace flowput::perception {

namespace {
// How many queries ahead the batch nearest_fast prefetches a query's grid entry and its candidate
// list (docs/PERCEPTION.md, "Tracking (ICP)").
// 16 / 8: from 8 / 4 to 48 / 24 the share of the look-ups in pipeline_bench's profile was flat
// within noise; 0 / 0 (no prefetch) was half as much again.
constexpr size_t kAheadGrid = 16, kAheadCand = 8;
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
  // The grid cell of p (z-major, then y, then x), -1 off the grid.
  std::ptrdiff_t cell_of(const Eigen::Vector3f& p) const {
    const Eigen::Vector3f g = (p - grid_min) * inv_cell;
    if (!(g.x() >= 0 && g.y() >= 0 && g.z() >= 0)) return -1;
    const int x = static_cast<int>(g.x()), y = static_cast<int>(g.y()), z = static_cast<int>(g.z());
    if (x >= nx || y >= ny || z >= nz) return -1;
    return static_cast<std::ptrdiff_t>((static_cast<size_t>(z) * ny + y) * nx + x);
  }
  std::pair<size_t, float> knn(const float* p) const {
    size_t idx = 0;
    float d2 = 0;
    nanoflann::KNNResultSet<float> result(1);
    result.init(&idx, &d2);
    tree.findNeighbors(result, p, nanoflann::SearchParams(10));
    return {idx, d2};
  }
  // Exact candidate lists (cells within exact_shell of the surface): every sample that is the
  // nearest one for some point of the cell, the one nearest to the cell's centre first
  // (grid_sample's answer), as indices into the tracking cloud: 4 bytes a candidate (with 16-byte
  // copies of the coordinates the lists were 6 MB for three models and missed the cache; the
  // cloud, ≈ 100 kB a model, stays in L2). grid[c] <= -2 holds -2 − (offset << kCountBits | count).
  static constexpr int kCountBits = 6;
  std::vector<std::int32_t> cand;
  std::atomic<bool> grid_built{false};

  void build_grid(const Aabb& bounds, float spacing, float margin, float exact_shell) {
    cell = spacing;
    inv_cell = 1.0f / cell;
    grid_min = bounds.min.array() - margin;
    const Eigen::Vector3f extent = bounds.max.array() + margin - grid_min.array();
    nx = static_cast<int>(std::ceil(extent.x() * inv_cell));
    ny = static_cast<int>(std::ceil(extent.y() * inv_cell));
    nz = static_cast<int>(std::ceil(extent.z() * inv_cell));
    grid.assign(static_cast<size_t>(nx) * ny * nz, -1);
    const auto& pts = adaptor.set->points;
    const size_t n = pts.size();
    neighbours.assign(n * kNeighbours, 0);
    for (size_t i = 0; i < n; ++i) {
      size_t idx[kNeighbours + 1];
      float d2[kNeighbours + 1];
      nanoflann::KNNResultSet<float> result(kNeighbours + 1);
      result.init(idx, d2);
      tree.findNeighbors(result, pts[i].data(), nanoflann::SearchParams(10));
      const size_t found = result.size();
      for (int k = 0; k < kNeighbours; ++k)  // idx[0] is the sample itself
        neighbours[i * kNeighbours + static_cast<size_t>(k)] =
            static_cast<std::int32_t>(idx[std::min<size_t>(static_cast<size_t>(k) + 1, found - 1)]);
    }
    const float keep = margin + cell, keep2 = keep * keep;
    const float shell2 = exact_shell * exact_shell;
    // Blocks of kBlock³ cells: each gets the samples that can be nearest to a point in it (a
    // superset of the Voronoi cells that meet the block, see candidates()); every cell's sample
    // nearest to its centre, and the candidate list of a cell within exact_shell, come from its
    // block's list, exactly (the nearest sample of any point in the block is on the list). One
    // k-d query and one radius search a block instead of a k-d query a cell.
    // Boxes are grown by a micrometre: a query point's cell comes from a float truncation and may
    // lie a rounding error outside the ideal box.
    constexpr int kBlock = 4;
    constexpr float kSlack = 1e-6f;
    const Eigen::Vector3f cell_half = Eigen::Vector3f::Constant(0.5f * cell + kSlack);
    cand.clear();
    std::vector<std::pair<unsigned, float>> found;
    std::vector<std::int32_t> block_list, cell_list;
    std::vector<std::pair<float, std::int32_t>> by_distance;
    for (int bz = 0; bz < nz; bz += kBlock)
      for (int by = 0; by < ny; by += kBlock)
        for (int bx = 0; bx < nx; bx += kBlock) {
          const Eigen::Vector3i lo(bx, by, bz), hi(std::min(nx, bx + kBlock), std::min(ny, by + kBlock), std::min(nz, bz + kBlock));
          const Eigen::Vector3f bmin = grid_min + cell * lo.cast<float>(), bmax = grid_min + cell * hi.cast<float>();
          const Eigen::Vector3f bc = 0.5f * (bmin + bmax), bh = (0.5f * (bmax - bmin)).array() + kSlack;
          const auto [s0, d0_2] = knn(bc.data());
          // No cell centre of the block within `keep` of a sample: all -1.
          if (std::sqrt(d0_2) - bh.norm() > keep) continue;
          const float u0 = far(pts[s0], bc, bh);
          const float r = u0 + bh.norm() + kSlack;
          found.clear();
          tree.radiusSearch(bc.data(), r * r, found, nanoflann::SearchParams(10, 0, true));  // sorted by distance to bc
          float u = u0;
          for (const auto& f : found) u = std::min(u, far(pts[f.first], bc, bh));
          block_list.clear();
          for (const auto& f : found)
            if (box_dist(pts[f.first], bc, bh) <= u + kSlack) block_list.push_back(static_cast<std::int32_t>(f.first));
          prune(bc, bh, block_list, /*against_all=*/false);
          for (int z = lo.z(); z < hi.z(); ++z)
            for (int y = lo.y(); y < hi.y(); ++y)
              for (int x = lo.x(); x < hi.x(); ++x) {
                const Eigen::Vector3f c = grid_min + cell * Eigen::Vector3f(x + 0.5f, y + 0.5f, z + 0.5f);
                std::int32_t best = -1;
                float best2 = std::numeric_limits<float>::max();
                for (const std::int32_t i : block_list) {
                  const float d2 = squared_distance(pts[static_cast<size_t>(i)], c);
                  if (d2 < best2 || (d2 == best2 && i < best)) best2 = d2, best = i;
                }
                if (best < 0 || best2 > keep2) continue;
                std::int32_t& g = grid[(static_cast<size_t>(z) * ny + y) * nx + x];
                g = best;
                if (best2 > shell2) continue;
                // The cell's own list, from the block's (every sample nearest to a point of the
                // cell is on it), the sample nearest to the centre first.
                float uc2 = std::numeric_limits<float>::max();
                for (const std::int32_t i : block_list) uc2 = std::min(uc2, far2(pts[static_cast<size_t>(i)], c, cell_half));
                const float uc = std::sqrt(uc2) + kSlack;
                by_distance.clear();
                for (const std::int32_t i : block_list)
                  if (i != best && box_dist2(pts[static_cast<size_t>(i)], c, cell_half) <= uc * uc)
                    by_distance.emplace_back(squared_distance(pts[static_cast<size_t>(i)], c), i);
                std::sort(by_distance.begin(), by_distance.end());
                cell_list.clear();
                cell_list.push_back(best);
                for (const auto& [d2, i] : by_distance) cell_list.push_back(i);
                prune(c, cell_half, cell_list, /*against_all=*/false);
                // A list too long for its count's bits (never seen: 4–5 on average) keeps the walk.
                if (cell_list.size() >= (1u << kCountBits) || (cand.size() >> (30 - kCountBits)) != 0) continue;
                g = -2 - static_cast<std::int32_t>((cand.size() << kCountBits) | cell_list.size());
                cand.insert(cand.end(), cell_list.begin(), cell_list.end());
              }
        }
  }

  // The same float operations as nanoflann's L2_Simple_Adaptor (dx² + dy² + dz², in that order),
  // so the nearest sample to a cell's centre is at the distance a k-d query finds (at an exact tie
  // the lower index; the k-d tree takes the first it visits).
  static float squared_distance(const Eigen::Vector3f& s, const Eigen::Vector3f& c) {
    const float dx = c.x() - s.x(), dy = c.y() - s.y(), dz = c.z() - s.z();
    return dx * dx + dy * dy + dz * dz;
  }
  // Distance from s to the farthest point of the box (centre c, half-extents h): no point of the
  // box is farther from s. For p in the box the nearest sample s* has |p − s*| ≤ |p − s| ≤ far(s),
  // so s* lies within U = min_s far(s) of the box.
  static float far(const Eigen::Vector3f& s, const Eigen::Vector3f& c, const Eigen::Vector3f& h) {
    return ((s - c).cwiseAbs() + h).norm();
  }
  static float box_dist(const Eigen::Vector3f& s, const Eigen::Vector3f& c, const Eigen::Vector3f& h) {
    return ((s - c).cwiseAbs() - h).cwiseMax(0.0f).norm();
  }
  static float far2(const Eigen::Vector3f& s, const Eigen::Vector3f& c, const Eigen::Vector3f& h) {
    return ((s - c).cwiseAbs() + h).squaredNorm();
  }
  static float box_dist2(const Eigen::Vector3f& s, const Eigen::Vector3f& c, const Eigen::Vector3f& h) {
    return ((s - c).cwiseAbs() - h).cwiseMax(0.0f).squaredNorm();
  }
  // Leaves out of `list` the samples s for which another sample t is strictly nearer to every
  // point of the box (centre c, half-extents h): |k − t|² − |k − s|² = 2k·(s − t) + |t|² − |s|² is
  // linear in k, so its largest value over the box is its value at c plus Σ hᵢ|2(s − t)ᵢ|; below
  // 0, s is nowhere the nearest. A nearest sample of some point is never left out, so the list
  // stays a superset of the Voronoi cells meeting the box. The first element is kept (a cell's
  // sample nearest to its centre). against_all: test against every other element ("strictly
  // nearer" has no cycles, so also against those left out: the same result); else only against
  // the elements before s that were kept (the list sorted by distance to c: fewer tests, a list
  // at most a little longer — still a superset).
  void prune(const Eigen::Vector3f& c, const Eigen::Vector3f& h, std::vector<std::int32_t>& list, bool against_all) const {
    const auto& pts = adaptor.set->points;
    size_t out = list.empty() ? 0 : 1;
    for (size_t i = 1; i < list.size(); ++i) {
      const Eigen::Vector3f& s = pts[static_cast<size_t>(list[i])];
      const float cs = (c - s).squaredNorm();
      bool dominated = false;
      const size_t n = against_all ? list.size() : out;
      for (size_t j = 0; j < n && !dominated; ++j) {
        if (against_all && j == i) continue;
        const Eigen::Vector3f& t = pts[static_cast<size_t>(list[j])];
        const Eigen::Vector3f g = 2.0f * (s - t);
        const float fc = (c - t).squaredNorm() - cs;
        dominated = fc + h.dot(g.cwiseAbs()) < -1e-9f;
      }
      // In place: before `out` the kept elements, between `out` and i processed ones (each still
      // an element of the set), from i on the rest; testing against them is testing against the set.
      if (!dominated) list[out++] = list[i];
    }
    list.resize(out);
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
  r.exact = true;
  return r;
}

// The grid once (call_once), its flag read first: call_once's own check cost ≈ 20 instructions a
// look-up, a tenth of one.
void ObjectModel::ensure_grid() const {
  Index& ix = *index_;
  if (ix.grid_built.load(std::memory_order_acquire)) return;
  std::call_once(ix.grid_once, [&] {
    ix.build_grid(bounds_, cfg_.tracking_spacing, cfg_.fast_margin, cfg_.exact_shell);
    ix.grid_built.store(true, std::memory_order_release);
  });
}

NearestResult ObjectModel::nearest_fast(const Eigen::Vector3f& p) const {
  if (tracking_.points.empty()) return {};
  ensure_grid();
  NearestResult r;
  nearest_in_cell(p, index_->cell_of(p), r);
  return r;
}

// Into `out` field by field rather than returned: the 12-byte struct came back through the stack,
// its bool stored as a byte and reloaded as part of a word (a failed store-to-load forward) on
// every look-up.
void ObjectModel::nearest_in_cell(const Eigen::Vector3f& p, std::ptrdiff_t cell, NearestResult& out) const {
  const Index& ix = *index_;
  if (cell >= 0) {
    std::int32_t idx = ix.grid[static_cast<size_t>(cell)];
    if (idx <= -2) {
      // Within exact_shell of the surface: the nearest of the cell's candidates is the nearest sample.
      const auto code = static_cast<std::uint32_t>(-2 - idx);
      const std::int32_t* c = &ix.cand[code >> Index::kCountBits];
      const std::int32_t* end = c + (code & ((1u << Index::kCountBits) - 1));
      const Eigen::Vector3f* pts = tracking_.points.data();
      auto d2_of = [&](std::int32_t i) {
        const Eigen::Vector3f& k = pts[static_cast<size_t>(i)];
        const float dx = k.x() - p.x(), dy = k.y() - p.y(), dz = k.z() - p.z();
        return dx * dx + dy * dy + dz * dz;
      };
      std::int32_t best_i = *c;
      float best = d2_of(*c);
      for (++c; c != end; ++c) {
        const float d2 = d2_of(*c);
        if (d2 < best) best = d2, best_i = *c;
      }
      out.index = best_i;
      out.distance = std::sqrt(best);
      out.exact = true;
      return;
    }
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
      out.index = idx;
      out.distance = std::sqrt(best);
      out.exact = false;
      return;
    }
  }
  out = nearest(p);
}

// Software pipelining over the queries: query i + kAheadGrid has its cell computed and the cell's
// grid entry prefetched; query i + kAheadCand (whose grid entry was prefetched kAheadGrid −
// kAheadCand queries ago, so is in cache by now) has its candidate list prefetched; query i is
// answered by nearest_in_cell, the single-point form's own code. The cells wait in a ring.
void ObjectModel::nearest_fast(std::span<const Eigen::Vector3f> q, std::span<NearestResult> out) const {
  if (q.size() != out.size())
    throw std::invalid_argument("ObjectModel::nearest_fast: " + std::to_string(q.size()) + " queries, " + std::to_string(out.size()) + " results");
  if (tracking_.points.empty()) {
    std::fill(out.begin(), out.end(), NearestResult{});
    return;
  }
  ensure_grid();
  const Index& ix = *index_;
  constexpr size_t kRing = 32;
  static_assert(kAheadCand < kAheadGrid && kAheadGrid < kRing && (kRing & (kRing - 1)) == 0);
  std::ptrdiff_t cells[kRing];
  const size_t n = q.size();
  // Inlined by force: GCC's IPA takes a separate fetch_list, whose only effect is a prefetch, for
  // a pure function and drops its calls (seen with GCC 12/-O2: no candidate prefetch was left).
  auto fetch_cell = [&](size_t j) __attribute__((always_inline)) {
    const std::ptrdiff_t c = ix.cell_of(q[j]);
    cells[j & (kRing - 1)] = c;
    if (c >= 0) __builtin_prefetch(&ix.grid[static_cast<size_t>(c)]);
  };
  auto fetch_list = [&](size_t j) __attribute__((always_inline)) {
    const std::ptrdiff_t c = cells[j & (kRing - 1)];
    if (c < 0) return;
    const std::int32_t v = ix.grid[static_cast<size_t>(c)];
    if (v > -2) return;
    const auto code = static_cast<std::uint32_t>(-2 - v);
    const std::int32_t* first = &ix.cand[code >> Index::kCountBits];
    __builtin_prefetch(first);
    __builtin_prefetch(first + (code & ((1u << Index::kCountBits) - 1)) - 1);
  };
  for (size_t j = 0; j < std::min(n, kAheadGrid); ++j) fetch_cell(j);
  for (size_t j = 0; j < std::min(n, kAheadCand); ++j) fetch_list(j);
  for (size_t i = 0; i < n; ++i) {
    if (i + kAheadGrid < n) fetch_cell(i + kAheadGrid);
    if (i + kAheadCand < n) fetch_list(i + kAheadCand);
    nearest_in_cell(q[i], cells[i & (kRing - 1)], out[i]);
  }
}

size_t ObjectModel::grid_bytes() const {
  if (tracking_.points.empty()) return 0;
  ensure_grid();
  const Index& ix = *index_;
  return ix.grid.size() * sizeof(std::int32_t) + ix.neighbours.size() * sizeof(std::int32_t) + ix.cand.size() * sizeof(std::int32_t);
}

int ObjectModel::grid_sample(const Eigen::Vector3f& p) const {
  if (tracking_.points.empty()) return -1;
  const Index& ix = *index_;
  ensure_grid();
  const std::ptrdiff_t cell = ix.cell_of(p);
  if (cell < 0) return -1;
  const std::int32_t v = ix.grid[static_cast<size_t>(cell)];
  return v <= -2 ? ix.cand[static_cast<std::uint32_t>(-2 - v) >> Index::kCountBits] : v;
}

}  // namespace flowput::perception
