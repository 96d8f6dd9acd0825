#pragma once
// A known tangible as perception uses it: the mesh, a dense tracking cloud (2 mm, §4.1.1) and a
// sparse fitness cloud (1 cm) sampled from it with outward normals, and a k-d tree over the
// tracking cloud for nearest-neighbour queries in the object frame.
//
// Lifetime: the k-d tree points into `tracking`; an ObjectModel is not copyable (move it, or hold
// it by shared_ptr). Thread safety: const methods may be called concurrently.
#include <cstddef>
#include <memory>
#include <span>
#include <string>

#include "core/mesh.hpp"
#include "core/point_set.hpp"

namespace flowput::perception {

struct ObjectModelConfig {
  float tracking_spacing = 0.002f;  // metres between tracking-cloud samples (§4.1.1: 2 mm)
  float fitness_spacing = 0.01f;    // metres between fitness-cloud samples (§4.1.1: 1 cm)
  // nearest_fast()'s grid reaches this far (metres) beyond the model's bounds; farther points
  // fall back to the k-d tree. Above the last ICP cut-off (1 cm), so the fine stage never does.
  float fast_margin = 0.012f;
  // Cells whose centre is within this distance (metres) of a sample keep the list of samples that
  // can be nearest to a point of the cell, so nearest_fast() is exact there (a few distances
  // instead of the walk). 5 mm: beyond that a scene point has a Tukey weight of at most
  // (1 − (5/6)²)² ≈ 0.09 in tracking's last stage. 0 = nowhere (the walk everywhere).
  float exact_shell = 0.005f;
};

struct NearestResult {
  int index = -1;         // into ObjectModel::tracking, -1 when the cloud is empty
  float distance = 0;     // metres
  bool exact = false;     // nearest_fast: from the cell's candidate list, the exact nearest sample
};

class ObjectModel {
 public:
  // Throws std::invalid_argument for an empty mesh.
  ObjectModel(std::string name, TriangleMesh mesh, const ObjectModelConfig& cfg = {});
  ~ObjectModel();
  ObjectModel(ObjectModel&&) noexcept;
  ObjectModel& operator=(ObjectModel&&) noexcept;
  ObjectModel(const ObjectModel&) = delete;
  ObjectModel& operator=(const ObjectModel&) = delete;

  const std::string& name() const { return name_; }
  const TriangleMesh& mesh() const { return mesh_; }
  const PointSet& tracking() const { return tracking_; }  // object frame, normals, source triangles
  const PointSet& fitness() const { return fitness_; }
  const Aabb& bounds() const { return bounds_; }

  // The tracking-cloud point nearest to p (object frame): exact, k-d tree.
  NearestResult nearest(const Eigen::Vector3f& p_object) const;
  // The same through a precomputed grid (a discretised distance field, built on first call or by
  // ModelDatabase::warm_up()). Within ObjectModelConfig::exact_shell of the surface each 2 mm cell
  // keeps the few samples that can be nearest to a point in it (Voronoi cells meeting the cell,
  // a superset): the nearest of them is the exact answer (`exact` set). Farther out: start at the
  // sample nearest to the centre of p's cell and walk to neighbouring samples (8 nearest of each)
  // while they are nearer to p, which ends at the exact nearest sample or at one next to it (a
  // local minimum over the sample graph). Points off the grid get nearest().
  NearestResult nearest_fast(const Eigen::Vector3f& p_object) const;
  // nearest_fast() of every point of q into out (out.size() == q.size(), else
  // std::invalid_argument): the same answer, bit for bit, as the single-point form. A query's grid
  // cell is fetched ahead of its turn and, once that is in cache, its candidate list, so the
  // look-ups' cache misses overlap instead of following one another (a query is ≈ 190
  // instructions: the out-of-order window holds barely one).
  void nearest_fast(std::span<const Eigen::Vector3f> q_object, std::span<NearestResult> out) const;
  // nearest_fast()'s starting sample alone, without the walk: the sample nearest to the centre
  // of p's 2 mm grid cell (-1 off the grid). Its distance to p exceeds the nearest sample's by at
  // most a cell diagonal (3.5 mm); for a quick test of "on the surface" (touch detection).
  int grid_sample(const Eigen::Vector3f& p_object) const;
  // Bytes held by nearest_fast()'s grid, the walk's neighbour lists and the candidate lists
  // (builds the grid if it is not built yet).
  size_t grid_bytes() const;

 private:
  struct Index;
  void ensure_grid() const;
  // nearest_fast() of p whose grid cell is `cell` (Index::cell_of(p); -1 off the grid).
  void nearest_in_cell(const Eigen::Vector3f& p, std::ptrdiff_t cell, NearestResult& out) const;
  std::string name_;
  TriangleMesh mesh_;
  PointSet tracking_, fitness_;
  Aabb bounds_;
  ObjectModelConfig cfg_;
  std::unique_ptr<Index> index_;
};

}  // namespace flowput::perception
