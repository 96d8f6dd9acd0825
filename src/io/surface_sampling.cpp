#include "io/surface_sampling.hpp"

#include <nanoflann.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>

#include "core/angles.hpp"

namespace flowput {
namespace {

// The elimination is random sequential adsorption of disks of diameter r (each kept sample
// excludes the others within r), which jams at a covered fraction θ = N·(π r²/4)/A of 0.547
// (Feder 1980). With kCandidatesPerSample candidates it stops short of jamming, at θ ≈ 0.44
// (measured on a 15 × 10 × 5 cm box at 2 mm and 1 cm: 0.435 and 0.43). So the output has
// θ·(4/π)/r² samples per m², which with r = spacing / 1.11 is 0.69 / spacing².
constexpr double kCoveredFraction = 0.44;

// Uniform in [0, 1) from 53 random bits; std::uniform_real_distribution is not the same on every
// standard library, this is (mt19937_64's output is fixed by the standard).
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

struct Cloud {
  const std::vector<Eigen::Vector3f>& pts;
  std::size_t kdtree_get_point_count() const { return pts.size(); }
  float kdtree_get_pt(std::size_t i, std::size_t dim) const { return pts[i][static_cast<int>(dim)]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const { return false; }
};
using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Cloud>, Cloud, 3, std::uint32_t>;

std::string millions(double n) {
  std::ostringstream s;
  s.precision(3);
  s << n / 1e6 << " million";
  return s.str();
}

}  // namespace

double expected_samples_per_area(double area_m2, double spacing_m) {
  const double r = spacing_m / kNearestOverRadius;
  return kCoveredFraction * (4 / kPiD) * area_m2 / (r * r);
}

PointSet sample_surface(const TriangleMesh& mesh, const SurfaceSamplingConfig& cfg) {
  const std::string who = "sample_surface: mesh '" + mesh.name + "'";
  if (!(cfg.spacing > 0) || !std::isfinite(cfg.spacing))
    throw std::invalid_argument("sample_surface: spacing must be a positive number of metres, got " + std::to_string(cfg.spacing));
  if (mesh.triangles.empty()) throw std::invalid_argument(who + " has no triangles");

  // Area-weighted choice of the triangle: cumulative areas (double: millions of small terms).
  const std::size_t T = mesh.triangles.size();
  std::vector<double> cumulative(T);
  std::vector<Eigen::Vector3f> normal(T);
  double area = 0;
  for (std::size_t t = 0; t < T; ++t) {
    const Eigen::Vector3d p0 = mesh.vertex(t, 0).cast<double>();
    const Eigen::Vector3d n = (mesh.vertex(t, 1).cast<double>() - p0).cross(mesh.vertex(t, 2).cast<double>() - p0);
    const double a = 0.5 * n.norm();
    area += a;
    cumulative[t] = area;
    normal[t] = a > 0 ? Eigen::Vector3f((n / n.norm()).cast<float>()) : Eigen::Vector3f::Zero();
  }
  if (!std::isfinite(area)) throw std::invalid_argument(who + " has non-finite vertices");
  if (area <= 0) throw std::invalid_argument(who + " has zero surface area (all triangles degenerate)");

  const double expected = expected_samples_per_area(area, cfg.spacing);
  const double wanted = std::ceil(std::max(1.0, expected) * kCandidatesPerSample);
  if (wanted > static_cast<double>(cfg.max_candidates)) {
    std::ostringstream s;
    s << who << " has " << area << " m² of surface: at a spacing of " << cfg.spacing * 1000 << " mm that is about "
      << millions(expected) << " samples from " << millions(wanted) << " candidates, more than the limit of "
      << millions(static_cast<double>(cfg.max_candidates)) << " candidates; use a larger spacing";
    throw std::invalid_argument(s.str());
  }

  // Dense candidates, independent and uniform over the surface, so their index order is a random
  // order for the elimination below.
  const auto M = static_cast<std::size_t>(wanted);
  std::mt19937_64 rng(cfg.seed);
  std::vector<Eigen::Vector3f> candidates(M);
  std::vector<std::uint32_t> source(M);
  for (std::size_t i = 0; i < M; ++i) {
    const double u = uniform01(rng) * area;
    const auto t = static_cast<std::size_t>(
        std::min<std::ptrdiff_t>(std::upper_bound(cumulative.begin(), cumulative.end(), u) - cumulative.begin(),
                                 static_cast<std::ptrdiff_t>(T) - 1));
    // Uniform on the triangle: sqrt warps the first coordinate so area is sampled evenly.
    const double s = std::sqrt(uniform01(rng)), r2 = uniform01(rng);
    const Eigen::Vector3d a = mesh.vertex(t, 0).cast<double>(), b = mesh.vertex(t, 1).cast<double>(),
                          c = mesh.vertex(t, 2).cast<double>();
    candidates[i] = ((1 - s) * a + s * (1 - r2) * b + s * r2 * c).cast<float>();
    source[i] = static_cast<std::uint32_t>(t);
  }

  // Poisson-disk elimination: keep a candidate, drop its neighbours within the exclusion radius
  // that face the same way (normals within 120°).
  const Cloud cloud{candidates};
  const KdTree tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  const float radius = static_cast<float>(cfg.spacing / kNearestOverRadius);
  std::vector<bool> removed(M, false);
  std::vector<std::pair<std::uint32_t, float>> near;
  PointSet out;
  out.points.reserve(static_cast<std::size_t>(expected * 1.2) + 1);
  for (std::size_t i = 0; i < M; ++i) {
    if (removed[i]) continue;
    const Eigen::Vector3f& n = normal[source[i]];
    out.points.push_back(candidates[i]);
    out.normals.push_back(n);
    out.triangles.push_back(static_cast<std::int32_t>(source[i]));
    tree.radiusSearch(candidates[i].data(), radius * radius, near, nanoflann::SearchParams(32, 0, false));
    for (const auto& [j, d2] : near)
      if (normal[source[j]].dot(n) > -0.5f) removed[j] = true;
  }
  out.width = static_cast<int>(out.points.size());
  out.height = 1;
  return out;
}

}  // namespace flowput
