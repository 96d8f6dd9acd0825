#pragma once
// A nanoflann k-d tree over a vector of points (perception's .cpp files only: nanoflann is a heavy
// template header, keep it out of the public headers). The points must outlive the tree.
#include <Eigen/Core>
#include <nanoflann.hpp>
#include <vector>

namespace flowput::perception {

struct PointsAdaptor {
  const std::vector<Eigen::Vector3f>* pts;
  size_t kdtree_get_point_count() const { return pts->size(); }
  float kdtree_get_pt(size_t i, size_t dim) const { return (*pts)[i][static_cast<int>(dim)]; }
  template <class Bbox>
  bool kdtree_get_bbox(Bbox&) const { return false; }
};
using PointTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PointsAdaptor>, PointsAdaptor, 3>;

}  // namespace flowput::perception
