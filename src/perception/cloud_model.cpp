#include "perception/cloud_model.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "perception/point_tree.hpp"

namespace flowput::perception {

namespace {
using VecAdaptor = PointsAdaptor;
using Tree = PointTree;
}  // namespace

float median_spacing(const std::vector<Eigen::Vector3f>& points) {
  if (points.size() < 2) return 0;
  VecAdaptor a{&points};
  Tree tree(3, a, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  std::vector<float> d;
  // A few thousand points are plenty for a median.
  const size_t step = std::max<size_t>(1, points.size() / 4000);
  for (size_t i = 0; i < points.size(); i += step) {
    size_t idx[2];
    float d2[2];
    nanoflann::KNNResultSet<float> r(2);
    r.init(idx, d2);
    tree.findNeighbors(r, points[i].data(), nanoflann::SearchParams(10));
    d.push_back(std::sqrt(d2[1]));
  }
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

void estimate_normals(PointSet& cloud, const NormalEstimationConfig& cfg) {
  std::vector<Eigen::Vector3f> pts;
  pts.reserve(cloud.size());
  for (const auto& p : cloud.points)
    if (p.allFinite()) pts.push_back(p);
  const int k = std::max(3, cfg.neighbours);
  if (pts.size() < static_cast<size_t>(k) + 1)
    throw std::invalid_argument("estimate_normals: " + std::to_string(pts.size()) + " finite points, need at least " + std::to_string(k + 1));
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
  for (const auto& p : pts) centroid += p;
  centroid /= static_cast<float>(pts.size());

  VecAdaptor a{&pts};
  Tree tree(3, a, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  std::vector<size_t> idx(static_cast<size_t>(k));
  std::vector<float> d2(static_cast<size_t>(k));
  std::vector<Eigen::Vector3f> out_pts(pts.size()), out_n(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) {
    nanoflann::KNNResultSet<float> r(static_cast<size_t>(k));
    r.init(idx.data(), d2.data());
    tree.findNeighbors(r, pts[i].data(), nanoflann::SearchParams(10));
    const size_t n = r.size();
    Eigen::Vector3f c = Eigen::Vector3f::Zero();
    for (size_t j = 0; j < n; ++j) c += pts[idx[j]];
    c /= static_cast<float>(n);
    Eigen::Matrix3f cov = Eigen::Matrix3f::Zero();
    for (size_t j = 0; j < n; ++j) {
      const Eigen::Vector3f q = pts[idx[j]] - c;
      cov += q * q.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> es(cov);
    Eigen::Vector3f nrm = es.eigenvectors().col(0).normalized();  // smallest eigenvalue: the plane's normal
    const Eigen::Vector3f toward = cfg.viewpoint ? Eigen::Vector3f(*cfg.viewpoint - pts[i]) : Eigen::Vector3f(pts[i] - centroid);
    if (nrm.dot(toward) < 0) nrm = -nrm;
    out_n[i] = nrm;
    out_pts[i] = cfg.project_to_plane ? Eigen::Vector3f(pts[i] - (pts[i] - c).dot(nrm) * nrm) : pts[i];
  }
  cloud.points = std::move(out_pts);
  cloud.normals = std::move(out_n);
  cloud.colors.clear();
  cloud.labels.clear();
  cloud.triangles.clear();
  cloud.width = static_cast<int>(cloud.points.size());
  cloud.height = 1;
}

Eigen::Matrix3f rest_rotation(const Eigen::Vector3f& up_file) {
  const Eigen::Vector3f z = up_file.normalized();
  // x: the file's x axis projected off the up direction (its y axis when x is (nearly) up).
  Eigen::Vector3f x = Eigen::Vector3f::UnitX() - z.x() * z;
  if (x.norm() < 0.1f) x = Eigen::Vector3f::UnitY() - z.y() * z;
  x.normalize();
  Eigen::Matrix3f R;
  R.row(0) = x.transpose();
  R.row(1) = z.cross(x).transpose();
  R.row(2) = z.transpose();
  return R;
}

Pose resting_frame(const std::vector<Eigen::Vector3f>& points_file, const Eigen::Vector3f& up_file) {
  if (!(up_file.norm() > 0)) throw std::invalid_argument("resting_frame: the up direction has zero length");
  const Eigen::Matrix3f R_rest_file = rest_rotation(up_file);
  std::vector<float> heights;
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  size_t n = 0;
  for (const auto& p : points_file) {
    if (!p.allFinite()) continue;
    const Eigen::Vector3f q = R_rest_file * p;
    heights.push_back(q.z());
    c += q.head<2>().cast<double>();
    ++n;
  }
  if (n == 0) throw std::invalid_argument("resting_frame: no finite point");
  c /= static_cast<double>(n);
  const auto q = heights.begin() + static_cast<std::ptrdiff_t>(0.005 * static_cast<double>(heights.size() - 1));
  std::nth_element(heights.begin(), q, heights.end());
  return make_pose(R_rest_file, Eigen::Vector3f(static_cast<float>(-c.x()), static_cast<float>(-c.y()), -*q));
}

TriangleMesh surfel_mesh(const PointSet& cloud, float radius) {
  if (cloud.normals.size() != cloud.points.size()) throw std::invalid_argument("surfel_mesh: the cloud needs one normal per point");
  if (!(radius > 0)) throw std::invalid_argument("surfel_mesh: the radius must be positive");
  TriangleMesh mesh;
  mesh.vertices.reserve(3 * cloud.size());
  mesh.triangles.reserve(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    const Eigen::Vector3f& n = cloud.normals[i];
    if (!p.allFinite() || !(n.norm() > 0.5f)) continue;
    // u, v: an orthonormal tangent basis with u × v = n, so corners at 0°, 120°, 240° wind
    // counter-clockwise seen from the normal's side.
    const Eigen::Vector3f u = n.unitOrthogonal();
    const Eigen::Vector3f v = n.cross(u);
    const int base = static_cast<int>(mesh.vertices.size());
    for (int k = 0; k < 3; ++k) {
      const float a = static_cast<float>(k) * 2.0943951f;
      mesh.vertices.push_back(p + radius * (std::cos(a) * u + std::sin(a) * v));
    }
    mesh.triangles.emplace_back(base, base + 1, base + 2);
  }
  return mesh;
}

ObjectModel model_from_cloud(std::string name, PointSet cloud, const CloudModelConfig& cfg) {
  if (cloud.normals.size() != cloud.points.size() || cfg.reestimate_normals) estimate_normals(cloud, cfg.normals);
  const float spacing = median_spacing(cloud.points);
  if (!(spacing > 0)) throw std::invalid_argument("model_from_cloud '" + name + "': the cloud's points coincide");
  TriangleMesh mesh = surfel_mesh(cloud, cfg.surfel_scale * spacing);
  mesh.name = name;
  return ObjectModel(std::move(name), std::move(mesh), cfg.model);
}

}  // namespace flowput::perception
