#include "sim/shapes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <stdexcept>
#include <utility>

#include "core/angles.hpp"

namespace flowput::sim {
namespace {

// Every directed edge must appear exactly once and its reverse exactly once: then every edge is
// shared by exactly two triangles that traverse it in opposite directions (closed, consistently
// wound, no T-junctions).
::testing::AssertionResult is_watertight(const TriangleMesh& m) {
  std::map<std::pair<int, int>, int> directed;
  for (const auto& t : m.triangles) {
    for (int k = 0; k < 3; ++k) {
      const int a = t[k], b = t[(k + 1) % 3];
      if (a < 0 || b < 0 || a >= static_cast<int>(m.vertices.size()) || b >= static_cast<int>(m.vertices.size()))
        return ::testing::AssertionFailure() << "index out of range";
      if (a == b) return ::testing::AssertionFailure() << "repeated vertex in a triangle";
      if (++directed[{a, b}] > 1) return ::testing::AssertionFailure() << "edge " << a << "->" << b << " used twice";
    }
  }
  for (const auto& [e, n] : directed)
    if (!directed.contains({e.second, e.first}))
      return ::testing::AssertionFailure() << "edge " << e.first << "->" << e.second << " has no opposite";
  return ::testing::AssertionSuccess();
}

// Degenerate = zero area relative to the edge lengths: 2·area / longest² is the triangle's
// height over its longest side; below 1e-3 it is a sliver no renderer or normal estimate likes.
::testing::AssertionResult no_degenerate_triangles(const TriangleMesh& m) {
  for (size_t t = 0; t < m.num_triangles(); ++t) {
    const Eigen::Vector3f a = m.vertex(t, 0), b = m.vertex(t, 1), c = m.vertex(t, 2);
    const float longest2 = std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
    const float ratio = m.face_normal_scaled(t).norm() / longest2;
    if (!(ratio > 1e-3f)) return ::testing::AssertionFailure() << "triangle " << t << " is degenerate (" << ratio << ")";
  }
  return ::testing::AssertionSuccess();
}

float longest_edge(const TriangleMesh& m) {
  float longest = 0;
  for (size_t t = 0; t < m.num_triangles(); ++t)
    for (int k = 0; k < 3; ++k) longest = std::max(longest, (m.vertex(t, k) - m.vertex(t, (k + 1) % 3)).norm());
  return longest;
}

// For a convex mesh and a segment p0–p1 inside it: the largest r such that the capsule
// (p0, p1, r) lies inside the mesh = the smallest distance from the segment to a face plane.
double inner_capsule_radius(const TriangleMesh& m, const Eigen::Vector3d& p0, const Eigen::Vector3d& p1) {
  double r = 1e30;
  for (size_t t = 0; t < m.num_triangles(); ++t) {
    const Eigen::Vector3d n = m.face_normal_scaled(t).cast<double>().normalized();
    const double c = n.dot(m.vertex(t, 0).cast<double>());
    r = std::min(r, c - std::max(n.dot(p0), n.dot(p1)));
  }
  return r;
}

double capsule_volume(double r, double length) { return kPiD * r * r * length + 4.0 / 3.0 * kPiD * r * r * r; }
double capsule_area(double r, double length) { return 2 * kPiD * r * length + 4 * kPiD * r * r; }

void expect_valid_solid(const TriangleMesh& m) {
  EXPECT_TRUE(is_watertight(m)) << m.name;
  EXPECT_TRUE(no_degenerate_triangles(m)) << m.name;
  EXPECT_GT(m.signed_volume(), 0.0f) << m.name;
  EXPECT_TRUE(m.uv.empty() || m.uv.size() == m.vertices.size());
}

TEST(Shapes, EveryNamedShapeIsAValidSolidOnTheTable) {
  for (const auto& name : shape_names()) {
    SCOPED_TRACE(name);
    const TriangleMesh m = make_shape(name);
    EXPECT_EQ(m.name, name);
    expect_valid_solid(m);
    const Aabb b = m.bounds();
    EXPECT_NEAR(b.min.z(), 0.0f, 1e-6f);                 // base on the table
    EXPECT_NEAR(b.center().x(), 0.0f, 1e-6f);            // centred in x/y
    EXPECT_NEAR(b.center().y(), 0.0f, 1e-6f);
    EXPECT_LE(longest_edge(m), 0.01f * (1 + 1e-5f));     // the renderer's bound
    EXPECT_GE(b.size().z(), 0.009f);                     // every shape stands out of the 5 mm noise
  }
}

// Sizes as the paper (§8.2) and the brief give them. Tolerance 1 mm on each side unless the
// shape's own tolerance is stated: heightfields and boxes are built to the exact size, round
// things are inscribed (at most r·(1 − cos(π/n)) smaller).
TEST(Shapes, NamedShapesHaveTheirSizes) {
  const std::map<std::string, Eigen::Vector3f> sizes = {
      {"relief_map", {0.158f, 0.100f, 0.048f}}, {"toy_car", {0.143f, 0.090f, 0.030f}},
      {"box_5x5x2", {0.05f, 0.05f, 0.02f}},     {"box_3x3x2", {0.03f, 0.03f, 0.02f}},
      {"keyboard", {0.44f, 0.13f, 0.025f}},    {"mug", {0.1050f, 0.080f, 0.095f}},
      {"pen", {0.14f, 0.010f, 0.010f}},         {"blob_small", {0.06f, 0.06f, 0.06f}}};
  for (const auto& [name, size] : sizes) {
    SCOPED_TRACE(name);
    const Eigen::Vector3f got = make_shape(name).bounds().size();
    if (name == "blob_small") {
      EXPECT_NEAR(got.maxCoeff(), 0.06f, 1e-5f);  // scaled so the largest side is the size
      EXPECT_GT(got.minCoeff(), 0.02f);           // tall enough to be found (§8.2)
      continue;
    }
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(got[k], size[k], 0.001f) << "axis " << k;
  }
}

TEST(Shapes, ExactSizesOfTheTangibles) {
  // Heightfields hit their extremes on grid points, so these are exact up to float rounding.
  const Eigen::Vector3f relief = relief_map().bounds().size();
  EXPECT_NEAR(relief.x(), 0.158f, 1e-6f);
  EXPECT_NEAR(relief.y(), 0.100f, 1e-6f);
  EXPECT_NEAR(relief.z(), 0.048f, 1e-6f);
  const Eigen::Vector3f car = toy_car().bounds().size();
  EXPECT_NEAR(car.x(), 0.143f, 1e-6f);
  EXPECT_NEAR(car.y(), 0.090f, 1e-6f);
  EXPECT_NEAR(car.z(), 0.030f, 1e-6f);
}

TEST(Shapes, UnknownNameListsTheKnownOnes) {
  try {
    make_shape("teapot");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("teapot"), std::string::npos);
    for (const auto& name : shape_names()) EXPECT_NE(what.find(name), std::string::npos) << name;
  }
}

TEST(Shapes, Deterministic) {
  for (const auto& name : {"relief_map", "blob_small", "toy_car"}) {
    const TriangleMesh a = make_shape(name), b = make_shape(name);
    EXPECT_EQ(a.vertices, b.vertices) << name;
    EXPECT_EQ(a.triangles, b.triangles) << name;
  }
  EXPECT_NE(blob(0.06f, 1).vertices, blob(0.06f, 2).vertices);
}

TEST(Primitives, BoxVolumeAndAreaAreExact) {
  const TriangleMesh m = box(0.05f, 0.03f, 0.02f, 0.004f);
  expect_valid_solid(m);
  EXPECT_NEAR(m.signed_volume(), 0.05 * 0.03 * 0.02, 1e-5 * 0.05 * 0.03 * 0.02);
  EXPECT_NEAR(m.surface_area(), 2 * (0.05 * 0.03 + 0.05 * 0.02 + 0.03 * 0.02), 1e-5 * 0.0062);
  const Aabb b = m.bounds();
  EXPECT_TRUE(b.min.isApprox(Eigen::Vector3f(-0.025f, -0.015f, 0.0f)));
  EXPECT_TRUE(b.max.isApprox(Eigen::Vector3f(0.025f, 0.015f, 0.02f)));
}

// A cylinder with n sides is a prism over the inscribed regular n-gon, whose area is
// (n/2)·r²·sin(2π/n): the volume must match that exactly and the true cylinder within the
// polygon's relative area deficit 1 − sin(2π/n)/(2π/n) (≈ 0.64 % for n = 32).
TEST(Primitives, CylinderMatchesTheInscribedPrismAndTheBound) {
  for (int n : {8, 32, 96}) {
    const double r = 0.02, h = 0.05;
    const TriangleMesh m = cylinder(static_cast<float>(r), static_cast<float>(h), n);
    expect_valid_solid(m);
    const double polygon = 0.5 * n * r * r * std::sin(2 * kPiD / n);
    const double perimeter = 2 * n * r * std::sin(kPiD / n);
    EXPECT_NEAR(m.signed_volume(), polygon * h, 1e-5 * polygon * h) << n;
    EXPECT_NEAR(m.surface_area(), 2 * polygon + perimeter * h, 1e-5 * (2 * polygon + perimeter * h)) << n;
    const double deficit = 1 - std::sin(2 * kPiD / n) / (2 * kPiD / n);
    const double exact = kPiD * r * r * h;
    EXPECT_LE(m.signed_volume(), exact);
    EXPECT_GE(m.signed_volume(), exact * (1 - deficit) * (1 - 1e-5));
  }
}

// An icosphere is convex and inscribed in its sphere (all vertices on it), so it lies inside the
// sphere and contains the ball of radius d = distance of the nearest face plane: the volume and
// the area are bracketed by those two balls'. The error is second order in the edge length, so
// each subdivision must shrink it by more than 3× (4× in the limit).
TEST(Primitives, IcosphereIsBracketedByItsInnerAndOuterBall) {
  const double R = 0.03;
  double previous_error = 1;
  for (int s = 0; s <= 4; ++s) {
    const TriangleMesh m = icosphere(static_cast<float>(R), s);
    expect_valid_solid(m);
    EXPECT_EQ(m.num_triangles(), 20u << (2 * s));
    const double d = inner_capsule_radius(m, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    const double V = m.signed_volume(), A = m.surface_area();
    EXPECT_LE(V, capsule_volume(R, 0) * (1 + 1e-5));
    EXPECT_GE(V, capsule_volume(d, 0) * (1 - 1e-5));
    EXPECT_LE(A, capsule_area(R, 0) * (1 + 1e-5));
    EXPECT_GE(A, capsule_area(d, 0) * (1 - 1e-5));
    const double error = 1 - V / capsule_volume(R, 0);
    if (s > 0) {
      EXPECT_LT(error, previous_error / 3) << s;
    }
    previous_error = error;
  }
  EXPECT_LT(previous_error, 0.003);  // s = 4: within 0.3 %
}

// x ↦ diag(rx, ry, rz)·x scales volumes by rx·ry·rz: an identity, not an approximation.
TEST(Primitives, EllipsoidIsTheScaledUnitIcosphere) {
  const TriangleMesh unit = icosphere(1.0f, 3), e = ellipsoid(0.04f, 0.02f, 0.01f, 3);
  expect_valid_solid(e);
  EXPECT_NEAR(e.signed_volume(), 0.04 * 0.02 * 0.01 * unit.signed_volume(), 1e-5 * e.signed_volume());
  const Eigen::Vector3f size = e.bounds().size();
  // The first subdivision puts vertices on ±x, ±y, ±z (midpoints of the icosahedron's edges
  // (±t, 0, ±1) etc.), so the bounding box is exactly 2·(rx, ry, rz).
  EXPECT_NEAR(size.x(), 0.08f, 1e-6f);
  EXPECT_NEAR(size.y(), 0.04f, 1e-6f);
  EXPECT_NEAR(size.z(), 0.02f, 1e-6f);
}

// A capsule along any axis: inscribed and convex, so bracketed like the sphere; its ends are
// where they were asked to be.
TEST(Primitives, CapsuleAlongAnyAxisIsBracketed) {
  const std::pair<Eigen::Vector3f, Eigen::Vector3f> axes[] = {
      {{0, 0, 0}, {0, 0, 0.08f}}, {{0.1f, -0.2f, 0.05f}, {0.02f, 0.03f, 0.11f}}, {{0, 0, 0}, {-0.05f, 0, 0}},
      {{0.01f, 0.01f, 0.01f}, {0.01f, 0.01f, 0.01f}}};
  const double r = 0.008;
  for (const auto& [p0, p1] : axes) {
    const TriangleMesh m = capsule(p0, p1, static_cast<float>(r), 24);
    expect_valid_solid(m);
    const double L = (p1 - p0).norm();
    const double d = inner_capsule_radius(m, p0.cast<double>(), p1.cast<double>());
    EXPECT_GT(d, 0.97 * r);
    EXPECT_LE(m.signed_volume(), capsule_volume(r, L) * (1 + 1e-5));
    EXPECT_GE(m.signed_volume(), capsule_volume(d, L) * (1 - 1e-5));
    // The far tip of the capsule lies on the axis, radius beyond p1.
    const Eigen::Vector3f dir = L > 0 ? Eigen::Vector3f((p1 - p0) / static_cast<float>(L)) : Eigen::Vector3f::UnitZ();
    float reach = -1e9f;
    for (const auto& v : m.vertices) reach = std::max(reach, (v - p0).dot(dir));
    EXPECT_NEAR(reach, L + r, 1e-6);
  }
}

TEST(Primitives, RoundedBoxIsBetweenItsInnerAndOuterBox) {
  const float sx = 0.06f, sy = 0.04f, sz = 0.03f, r = 0.006f;
  const TriangleMesh m = rounded_box(sx, sy, sz, r);
  expect_valid_solid(m);
  // Exact rounded box: box minus edge and corner material.
  const double exact = sx * sy * sz - (4 - kPiD) * r * r * (sx + sy + sz - 6 * r) - (8 - 4.0 / 3 * kPiD) * r * r * r;
  EXPECT_LE(m.signed_volume(), exact * (1 + 1e-5));
  EXPECT_GT(m.signed_volume(), exact * 0.99);  // chords across the 6 mm roundings: < 1 %
  EXPECT_TRUE(m.bounds().size().isApprox(Eigen::Vector3f(sx, sy, sz), 1e-5f));
  EXPECT_THROW(rounded_box(0.02f, 0.02f, 0.02f, 0.011f), std::invalid_argument);
}

// Midpoint splits keep every new triangle in the plane of its parent: area and volume stay the
// same up to float rounding, the mesh stays watertight, the bound holds, uv is interpolated.
TEST(SubdivideLongEdges, KeepsTheSurfaceAndMeetsTheBound) {
  for (const auto& name : {"relief_map", "toy_car", "mug", "box_5x5x2"}) {
    const TriangleMesh coarse = make_shape(name, 1.0f);  // no splitting at 1 m
    for (float max_edge : {0.01f, 0.004f}) {
      const TriangleMesh fine = subdivide_long_edges(coarse, max_edge);
      SCOPED_TRACE(std::string(name) + " " + std::to_string(max_edge));
      expect_valid_solid(fine);
      EXPECT_LE(longest_edge(fine), max_edge);
      EXPECT_NEAR(fine.surface_area(), coarse.surface_area(), 1e-5 * coarse.surface_area());
      EXPECT_NEAR(fine.signed_volume(), coarse.signed_volume(), 1e-5 * coarse.signed_volume());
    }
  }
}

TEST(SubdivideLongEdges, InterpolatesUvAndLeavesShortMeshesAlone) {
  TriangleMesh tri;
  tri.vertices = {{0, 0, 0}, {0.1f, 0, 0}, {0, 0.05f, 0}};
  tri.triangles = {{0, 1, 2}};
  tri.uv = {{0, 0}, {1, 0}, {0, 1}};
  const TriangleMesh fine = subdivide_long_edges(tri, 0.01f);
  ASSERT_EQ(fine.uv.size(), fine.vertices.size());
  EXPECT_LE(longest_edge(fine), 0.01f);
  EXPECT_NEAR(fine.surface_area(), tri.surface_area(), 1e-6 * tri.surface_area());
  for (size_t k = 0; k < fine.vertices.size(); ++k) {  // uv is the affine map (10x, 20y)
    EXPECT_NEAR(fine.uv[k].x(), fine.vertices[k].x() * 10, 1e-5f);
    EXPECT_NEAR(fine.uv[k].y(), fine.vertices[k].y() * 20, 1e-5f);
  }
  const TriangleMesh same = subdivide_long_edges(tri, 1.0f);
  EXPECT_EQ(same.vertices, tri.vertices);
  EXPECT_EQ(same.triangles, tri.triangles);
  EXPECT_TRUE(subdivide_long_edges(TriangleMesh{}, 0.01f).triangles.empty());
  EXPECT_THROW(subdivide_long_edges(tri, 0.0f), std::invalid_argument);
}

TEST(Shapes, ToyCarPartsAreWhereTheLayoutSays) {
  const ToyCarLayout L;
  const TriangleMesh car = toy_car();
  // Roof: the highest points are inside the roof box, and the roof is a real patch (not a
  // single peak); wheels reach the table and stick out.
  float wheel_bottom = 1, y_max = 0;
  int roof_vertices = 0;
  for (const auto& v : car.vertices) {
    if (v.z() > L.roof_z_min) {
      ++roof_vertices;
      EXPECT_GE(v.x(), L.roof_x_min - 0.005f);  // the layout's stated ± 5 mm
      EXPECT_LE(v.x(), L.roof_x_max + 0.005f);
      EXPECT_LE(std::abs(v.y()), L.roof_half_width + 0.005f);
    }
    if (std::abs(v.y()) >= L.wheel_inner_y) {
      wheel_bottom = std::min(wheel_bottom, v.z());
      y_max = std::max(y_max, std::abs(v.y()));
      EXPECT_LE((Eigen::Vector2f(std::abs(v.x()) - L.wheel_x, v.z() - L.wheel_radius)).norm(), L.wheel_radius + 1e-6f);
    }
  }
  EXPECT_GT(roof_vertices, 200);  // ≈ 3.6 × 5.6 cm on a 1.8 mm grid
  EXPECT_NEAR(wheel_bottom, 0.0f, 1e-6f);
  EXPECT_NEAR(y_max, L.width / 2, 1e-6f);
}

}  // namespace
}  // namespace flowput::sim
