#include "sim/shapes.hpp"

#include "core/angles.hpp"
#include "sim/random.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <unordered_map>

namespace flowput::sim {
namespace {

void translate(TriangleMesh& m, const Eigen::Vector3f& t) {
  for (auto& v : m.vertices) v += t;
}

// Moves the mesh so its bounding box is centred in x/y and its lowest point is on z = 0.
void place_on_table(TriangleMesh& m) {
  const Aabb b = m.bounds();
  translate(m, Eigen::Vector3f(-b.center().x(), -b.center().y(), -b.min.z()));
}

void flip_winding(TriangleMesh& m) {
  for (auto& t : m.triangles) std::swap(t[1], t[2]);
}

// Adds the quad a-b-c-d (counter-clockwise seen from outside) as two triangles.
void add_quad(TriangleMesh& m, int a, int b, int c, int d) {
  m.triangles.emplace_back(a, b, c);
  m.triangles.emplace_back(a, c, d);
}

// Closed solid between z = z_bottom(x, y) and z = z_top(x, y) over the rectangle
// [x0, x1] × [y0, y1], sampled on an nx × ny grid, with vertical side walls. Requires
// z_top > z_bottom everywhere (else the walls degenerate).
TriangleMesh heightfield_solid(float x0, float x1, float y0, float y1, int nx, int ny,
                               const std::function<float(float, float)>& z_top,
                               const std::function<float(float, float)>& z_bottom) {
  TriangleMesh m;
  const int row = nx + 1;
  const int layer = (nx + 1) * (ny + 1);
  m.vertices.resize(2 * static_cast<size_t>(layer));
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) {
      const float x = x0 + (x1 - x0) * static_cast<float>(i) / static_cast<float>(nx);
      const float y = y0 + (y1 - y0) * static_cast<float>(j) / static_cast<float>(ny);
      m.vertices[j * row + i] = {x, y, z_top(x, y)};
      m.vertices[layer + j * row + i] = {x, y, z_bottom(x, y)};
    }
  }
  auto top = [&](int i, int j) { return j * row + i; };
  auto bot = [&](int i, int j) { return layer + j * row + i; };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      // Alternate the diagonal so the surface has no preferred direction.
      if ((i + j) % 2 == 0) {
        add_quad(m, top(i, j), top(i + 1, j), top(i + 1, j + 1), top(i, j + 1));
        add_quad(m, bot(i, j), bot(i, j + 1), bot(i + 1, j + 1), bot(i + 1, j));
      } else {
        add_quad(m, top(i + 1, j), top(i + 1, j + 1), top(i, j + 1), top(i, j));
        add_quad(m, bot(i + 1, j), bot(i, j), bot(i, j + 1), bot(i + 1, j + 1));
      }
    }
  }
  for (int i = 0; i < nx; ++i) {  // walls at y0 (normal -y) and y1 (normal +y)
    add_quad(m, bot(i, 0), bot(i + 1, 0), top(i + 1, 0), top(i, 0));
    add_quad(m, bot(i + 1, ny), bot(i, ny), top(i, ny), top(i + 1, ny));
  }
  for (int j = 0; j < ny; ++j) {  // walls at x0 (normal -x) and x1 (normal +x)
    add_quad(m, bot(0, j + 1), bot(0, j), top(0, j), top(0, j + 1));
    add_quad(m, bot(nx, j), bot(nx, j + 1), top(nx, j + 1), top(nx, j));
  }
  return m;
}

// Inserts points so no segment of the polyline is longer than max_step.
std::vector<Eigen::Vector2f> resample(const std::vector<Eigen::Vector2f>& polyline, float max_step) {
  std::vector<Eigen::Vector2f> out;
  for (size_t k = 0; k + 1 < polyline.size(); ++k) {
    const Eigen::Vector2f a = polyline[k], b = polyline[k + 1];
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / max_step)));
    for (int s = 0; s < n; ++s) out.push_back(a + (b - a) * (static_cast<float>(s) / static_cast<float>(n)));
  }
  out.push_back(polyline.back());
  return out;
}

// Solid of revolution around z. `profile` holds (r, z) points running from the axis (r = 0) back
// to the axis; points with r = 0 become poles. The winding is fixed up so the result is outward.
TriangleMesh revolve(const std::vector<Eigen::Vector2f>& profile, int segments) {
  TriangleMesh m;
  std::vector<int> ring_start;  // first vertex of each profile point's ring (poles: 1 vertex)
  for (const auto& p : profile) {
    ring_start.push_back(static_cast<int>(m.vertices.size()));
    if (p.x() <= 0.0f) {
      m.vertices.emplace_back(0.0f, 0.0f, p.y());
      continue;
    }
    for (int s = 0; s < segments; ++s) {
      const float a = 2.0f * kPi * static_cast<float>(s) / static_cast<float>(segments);
      m.vertices.emplace_back(p.x() * std::cos(a), p.x() * std::sin(a), p.y());
    }
  }
  for (size_t k = 0; k + 1 < profile.size(); ++k) {
    const bool pole0 = profile[k].x() <= 0.0f, pole1 = profile[k + 1].x() <= 0.0f;
    const int r0 = ring_start[k], r1 = ring_start[k + 1];
    for (int s = 0; s < segments; ++s) {
      const int t = (s + 1) % segments;
      if (pole0 && pole1) break;
      if (pole0) m.triangles.emplace_back(r0, r1 + s, r1 + t);
      else if (pole1) m.triangles.emplace_back(r0 + s, r1, r0 + t);
      else add_quad(m, r0 + s, r1 + s, r1 + t, r0 + t);
    }
  }
  if (m.signed_volume() < 0) flip_winding(m);
  return m;
}

// Closed tube of radius `a` along the arc of radius R around `centre` in the x–z plane, from
// angle t0 to t1 (t measured from +x towards +z), capped with flat discs at both ends.
TriangleMesh arc_tube(const Eigen::Vector3f& centre, float R, float t0, float t1, float a,
                      int steps, int sides) {
  TriangleMesh m;
  for (int k = 0; k <= steps; ++k) {
    const float t = t0 + (t1 - t0) * static_cast<float>(k) / static_cast<float>(steps);
    const Eigen::Vector3f radial(std::cos(t), 0.0f, std::sin(t));
    for (int s = 0; s < sides; ++s) {
      const float phi = 2.0f * kPi * static_cast<float>(s) / static_cast<float>(sides);
      const Eigen::Vector3f off = a * (std::cos(phi) * radial + std::sin(phi) * Eigen::Vector3f::UnitY());
      m.vertices.push_back(centre + R * radial + off);
    }
  }
  for (int k = 0; k < steps; ++k)
    for (int s = 0; s < sides; ++s)
      add_quad(m, k * sides + s, k * sides + (s + 1) % sides, (k + 1) * sides + (s + 1) % sides,
               (k + 1) * sides + s);
  for (int end = 0; end < 2; ++end) {
    const float t = end == 0 ? t0 : t1;
    const int c = static_cast<int>(m.vertices.size());
    m.vertices.push_back(centre + R * Eigen::Vector3f(std::cos(t), 0.0f, std::sin(t)));
    const int ring = end == 0 ? 0 : steps * sides;
    for (int s = 0; s < sides; ++s) {
      const int s1 = (s + 1) % sides;
      if (end == 0) m.triangles.emplace_back(c, ring + s1, ring + s);
      else m.triangles.emplace_back(c, ring + s, ring + s1);
    }
  }
  if (m.signed_volume() < 0) flip_winding(m);
  return m;
}

// Closed frustum-shaped box: bottom rectangle (centre, half sizes hb) at z0, top rectangle
// (same centre, half sizes ht) at z1. Used for key caps.
TriangleMesh frustum_box(const Eigen::Vector2f& c, const Eigen::Vector2f& hb, const Eigen::Vector2f& ht,
                         float z0, float z1) {
  TriangleMesh m;
  const float sx[4] = {-1, 1, 1, -1}, sy[4] = {-1, -1, 1, 1};
  for (int k = 0; k < 4; ++k) m.vertices.emplace_back(c.x() + sx[k] * hb.x(), c.y() + sy[k] * hb.y(), z0);
  for (int k = 0; k < 4; ++k) m.vertices.emplace_back(c.x() + sx[k] * ht.x(), c.y() + sy[k] * ht.y(), z1);
  add_quad(m, 0, 3, 2, 1);  // bottom
  add_quad(m, 4, 5, 6, 7);  // top
  for (int k = 0; k < 4; ++k) add_quad(m, k, (k + 1) % 4, 4 + (k + 1) % 4, 4 + k);
  return m;
}

float smoothstep(float e0, float e1, float x) {
  const float t = std::clamp((x - e0) / (e1 - e0), 0.0f, 1.0f);
  return t * t * (3.0f - 2.0f * t);
}

}  // namespace

// ---- primitives ----

TriangleMesh box(float sx, float sy, float sz, float max_cell) {
  // A box is a heightfield solid with a flat top; its walls are split vertically afterwards.
  const int nx = std::max(1, static_cast<int>(std::ceil(sx / max_cell)));
  const int ny = std::max(1, static_cast<int>(std::ceil(sy / max_cell)));
  TriangleMesh m = heightfield_solid(-sx / 2, sx / 2, -sy / 2, sy / 2, nx, ny,
                                     [sz](float, float) { return sz; }, [](float, float) { return 0.0f; });
  return subdivide_long_edges(m, std::sqrt(2.0f) * max_cell * 1.0001f);
}

TriangleMesh rounded_box(float sx, float sy, float sz, float radius, int segments) {
  if (!(radius > 0) || 2 * radius > std::min({sx, sy, sz}))
    throw std::invalid_argument("rounded_box: radius must be in (0, min size / 2]");
  // Grid-subdivided cube; each vertex p moves to c + radius·(p − c)/|p − c|, where c is p clamped
  // to the inner box (the box shrunk by radius). Face interiors stay flat, edges become
  // cylinders, corners spheres.
  const float m_cell = std::max({sx, sy, sz}) / static_cast<float>(segments);
  TriangleMesh m = box(sx, sy, sz, m_cell);
  const Eigen::Vector3f half(sx / 2 - radius, sy / 2 - radius, sz / 2 - radius);
  for (auto& v : m.vertices) {
    const Eigen::Vector3f p = v - Eigen::Vector3f(0, 0, sz / 2);
    const Eigen::Vector3f c = p.cwiseMax(-half).cwiseMin(half);
    const Eigen::Vector3f d = p - c;
    v = c + radius * d.normalized() + Eigen::Vector3f(0, 0, sz / 2);
  }
  return m;
}

TriangleMesh icosphere(float radius, int subdivisions) {
  const float t = (1.0f + std::sqrt(5.0f)) / 2.0f;
  TriangleMesh m;
  m.vertices = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  m.triangles = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                 {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                 {3, 8, 9},  {4, 9, 5},  {2, 4, 11},  {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (auto& v : m.vertices) v.normalize();
  for (int s = 0; s < subdivisions; ++s) {
    std::unordered_map<std::uint64_t, int> mid;
    auto midpoint = [&](int a, int b) {
      const std::uint64_t key = (static_cast<std::uint64_t>(std::min(a, b)) << 32) | static_cast<std::uint32_t>(std::max(a, b));
      auto [it, inserted] = mid.try_emplace(key, static_cast<int>(m.vertices.size()));
      if (inserted) m.vertices.push_back((m.vertices[a] + m.vertices[b]).normalized());
      return it->second;
    };
    std::vector<Eigen::Vector3i> next;
    next.reserve(m.triangles.size() * 4);
    for (const auto& tri : m.triangles) {
      const int ab = midpoint(tri[0], tri[1]), bc = midpoint(tri[1], tri[2]), ca = midpoint(tri[2], tri[0]);
      next.emplace_back(tri[0], ab, ca);
      next.emplace_back(tri[1], bc, ab);
      next.emplace_back(tri[2], ca, bc);
      next.emplace_back(ab, bc, ca);
    }
    m.triangles = std::move(next);
  }
  for (auto& v : m.vertices) v *= radius;
  return m;
}

TriangleMesh ellipsoid(float rx, float ry, float rz, int subdivisions) {
  TriangleMesh m = icosphere(1.0f, subdivisions);
  for (auto& v : m.vertices) v = v.cwiseProduct(Eigen::Vector3f(rx, ry, rz));
  return m;
}

TriangleMesh cylinder(float radius, float height, int segments) {
  // Caps as concentric rings (not one fan) so their triangles stay small.
  const int rings = std::max(1, static_cast<int>(std::ceil(radius / 0.01f)));
  std::vector<Eigen::Vector2f> profile;
  for (int k = 0; k <= rings; ++k) profile.emplace_back(radius * static_cast<float>(k) / static_cast<float>(rings), 0.0f);
  profile.emplace_back(radius, height);
  for (int k = rings - 1; k >= 0; --k) profile.emplace_back(radius * static_cast<float>(k) / static_cast<float>(rings), height);
  return revolve(profile, segments);
}

TriangleMesh capsule(const Eigen::Vector3f& p0, const Eigen::Vector3f& p1, float radius, int segments) {
  const float length = (p1 - p0).norm();
  const int quarter = std::max(2, segments / 4);  // latitude steps per hemisphere
  std::vector<Eigen::Vector2f> profile;
  for (int k = 0; k <= quarter; ++k) {  // lower hemisphere, from the pole outwards
    const float a = -kPi / 2 + (kPi / 2) * static_cast<float>(k) / static_cast<float>(quarter);
    profile.emplace_back(radius * std::cos(a), radius * std::sin(a));
  }
  for (int k = 0; k <= quarter; ++k) {  // upper hemisphere, from the equator to the pole
    const float a = (kPi / 2) * static_cast<float>(k) / static_cast<float>(quarter);
    profile.emplace_back(radius * std::cos(a), length + radius * std::sin(a));
  }
  profile.front().x() = 0.0f;
  profile.back().x() = 0.0f;
  if (length == 0.0f) profile.erase(profile.begin() + quarter + 1);  // both equators coincide
  TriangleMesh m = revolve(profile, segments);
  const Eigen::Vector3f axis = length > 0 ? Eigen::Vector3f((p1 - p0) / length) : Eigen::Vector3f::UnitZ();
  // Rotation taking z onto the axis: columns are an orthonormal basis with the axis as third.
  const Eigen::Vector3f helper = std::abs(axis.x()) < 0.9f ? Eigen::Vector3f::UnitX() : Eigen::Vector3f::UnitY();
  const Eigen::Vector3f e0 = helper.cross(axis).normalized(), e1 = axis.cross(e0);
  Eigen::Matrix3f R;
  R << e0, e1, axis;
  for (auto& v : m.vertices) v = R * v + p0;
  return m;
}

// ---- tangibles ----

TriangleMesh relief_map() {
  constexpr float sx = 0.158f, sy = 0.100f, base = 0.006f, top = 0.048f;
  // Terrain in units of the map: two mountains joined by a ridge, hills, a valley along a
  // river, plus a little fixed-seed roughness. Normalised so the highest grid point is `top`.
  struct Bump { float x, y, sx, sy, h; };
  const Bump bumps[] = {{-0.035f, 0.012f, 0.020f, 0.016f, 1.00f},  // main peak
                        {0.030f, 0.022f, 0.016f, 0.013f, 0.78f},   // second peak
                        {-0.002f, 0.020f, 0.030f, 0.008f, 0.35f},  // saddle ridge
                        {0.052f, -0.028f, 0.013f, 0.011f, 0.40f},  // hill
                        {-0.058f, -0.030f, 0.014f, 0.012f, 0.30f}, // hill
                        {0.000f, -0.036f, 0.030f, 0.010f, 0.18f}};
  SplitMix64 rng{20180901};
  std::vector<Bump> knolls;  // small random hills and spurs: the terrain's roughness
  for (int k = 0; k < 60; ++k)
    knolls.push_back({rng.uniform(-sx / 2, sx / 2), rng.uniform(-sy / 2, sy / 2), rng.uniform(0.003f, 0.008f),
                      rng.uniform(0.003f, 0.008f), rng.uniform(-0.06f, 0.12f)});
  auto terrain = [&](float x, float y) {
    float h = 0.08f;
    for (const auto& b : bumps) {
      const float dx = (x - b.x) / b.sx, dy = (y - b.y) / b.sy;
      h += b.h * std::exp(-0.5f * (dx * dx + dy * dy));
    }
    for (const auto& b : knolls) {
      const float dx = (x - b.x) / b.sx, dy = (y - b.y) / b.sy;
      h += b.h * std::exp(-0.5f * (dx * dx + dy * dy)) * std::min(1.0f, 2 * h);
    }
    // River valley: a winding band across the map.
    const float river = y + 0.012f - 0.010f * std::sin(x * 45.0f);
    h *= 1.0f - 0.6f * std::exp(-river * river / (2 * 0.006f * 0.006f));
    return std::max(h, 0.02f);
  };
  constexpr int nx = 80, ny = 50;
  float peak = 0;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i)
      peak = std::max(peak, terrain(-sx / 2 + sx * static_cast<float>(i) / nx, -sy / 2 + sy * static_cast<float>(j) / ny));
  const float scale = (top - base) / peak;
  TriangleMesh m = heightfield_solid(-sx / 2, sx / 2, -sy / 2, sy / 2, nx, ny,
                                     [&](float x, float y) { return base + scale * terrain(x, y); },
                                     [](float, float) { return 0.0f; });
  m.name = "relief_map";
  return m;
}

TriangleMesh toy_car() {
  const ToyCarLayout L;
  const float hx = L.length / 2, hy = L.body_half_width;
  auto body_top = [&](float x, float y) {
    // Bonnet and boot around 1.9 cm, the bonnet dropping 3 mm towards the front.
    float z = 0.019f - 0.003f * smoothstep(0.03f, hx, x) - 0.001f * smoothstep(-0.04f, -hx, x);
    // Rounded edges: a 5 mm fillet seen in the cross-section, plan corners rounded with 2 cm.
    constexpr float fillet = 0.005f, corner = 0.02f;
    const float qx = std::abs(x) - (hx - corner), qy = std::abs(y) - (hy - corner);
    const float outside = std::hypot(std::max(qx, 0.0f), std::max(qy, 0.0f)) + std::min(std::max(qx, qy), 0.0f);
    const float d = std::clamp(corner - outside, 0.0f, fillet);  // distance inside the rounded plan
    z -= fillet - std::sqrt(fillet * fillet - (fillet - d) * (fillet - d));
    // Cabin: windscreen rising 1.7 cm in front of the roof, rear window 1.2 cm behind it.
    // The ramps end 2 mm inside the roof box, so everything above roof_z_min lies within
    // ToyCarLayout's roof box ± 5 mm.
    const float fx = std::min(smoothstep(L.roof_x_max + 0.015f, L.roof_x_max - 0.002f, x),
                              smoothstep(L.roof_x_min - 0.010f, L.roof_x_min + 0.002f, x));
    const float fy = smoothstep(L.roof_half_width + 0.006f, L.roof_half_width - 0.002f, std::abs(y));
    const float roof = L.height - 0.004f * (x * x / (0.02f * 0.02f) + y * y / (0.03f * 0.03f)) * 0.25f;
    const float cabin = z + (roof - z) * fx * fy;
    return std::max(z, cabin);
  };
  const int nx = 80, ny = 44;  // ≈ 1.8 mm cells
  TriangleMesh m = heightfield_solid(-hx, hx, -hy, hy, nx, ny, body_top,
                                     [&](float, float) { return L.body_bottom; });
  for (float sx : {-1.0f, 1.0f}) {
    for (float sy : {-1.0f, 1.0f}) {
      // Cylinder around z from 0 to its width, turned about x so its axis points away from the
      // body: R_x(−90°) (x, y, z) → (x, z, −y) for +y, R_x(+90°) (x, y, z) → (x, −z, y) for −y.
      TriangleMesh w = cylinder(L.wheel_radius, L.width / 2 - L.wheel_inner_y, 32);
      for (auto& v : w.vertices) {
        const Eigen::Vector3f p = v;
        v = sy > 0 ? Eigen::Vector3f(p.x(), p.z() + L.wheel_inner_y, -p.y())
                   : Eigen::Vector3f(p.x(), -p.z() - L.wheel_inner_y, p.y());
        v += Eigen::Vector3f(sx * L.wheel_x, 0.0f, L.wheel_radius);
      }
      append(m, w);
    }
  }
  m.name = "toy_car";
  return m;
}

TriangleMesh blob(float size, std::uint64_t seed) {
  SplitMix64 rng{seed * 0x2545F4914F6CDD1Dull + 7};
  struct Term { Eigen::Vector3f k; float phase, amp; };
  std::vector<Term> terms;
  for (int i = 0; i < 6; ++i) {
    Eigen::Vector3f k(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    k = k.normalized() * rng.uniform(1.5f, 3.5f);  // low frequencies only: smooth
    terms.push_back({k, rng.uniform(0, 2 * kPi), rng.uniform(0.04f, 0.09f)});
  }
  TriangleMesh m = icosphere(1.0f, 4);
  for (auto& v : m.vertices) {
    float r = 1.0f;  // amplitudes sum below 0.55, so r > 0.45: stays star-shaped and outward
    for (const auto& t : terms) r += t.amp * std::sin(t.k.dot(v) + t.phase);
    v *= r;
    v.z() *= 0.7f;
  }
  const float extent = m.bounds().size().maxCoeff();
  for (auto& v : m.vertices) v *= size / extent;
  place_on_table(m);
  return m;
}

// ---- clutter ----

TriangleMesh keyboard() {
  constexpr float sx = 0.44f, sy = 0.13f, slab = 0.016f, cap = 0.009f, u = 0.0185f;
  TriangleMesh m = box(sx, sy, slab);
  // Rows from the back (+y) to the front; each entry is a key width in units, negative = gap.
  const std::vector<std::vector<float>> main_rows = {
      {1, -1, 1, 1, 1, 1, -0.5f, 1, 1, 1, 1, -0.5f, 1, 1, 1, 1},
      {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 2},
      {1.5f, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1.5f},
      {1.75f, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 2.25f},
      {2.25f, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 2.75f},
      {1.25f, 1.25f, 1.25f, 6.25f, 1.25f, 1.25f, 1.25f, 1.25f}};
  const std::vector<std::vector<float>> nav_rows = {{1, 1, 1}, {1, 1, 1}, {1, 1, 1}, {}, {-1, 1}, {1, 1, 1}};
  const std::vector<std::vector<float>> pad_rows = {{}, {1, 1, 1, 1}, {1, 1, 1, 1}, {1, 1, 1, 1}, {1, 1, 1, 1}, {2, 1, 1}};
  const float total = 15 + 0.5f + 3 + 0.5f + 4;
  const float x_start = -total * u / 2, y_start = 3 * u;
  auto place_block = [&](const std::vector<std::vector<float>>& rows, float x0) {
    for (size_t r = 0; r < rows.size(); ++r) {
      float x = x0;
      const float yc = y_start - (static_cast<float>(r) + 0.5f) * u;
      for (float w : rows[r]) {
        if (w < 0) { x -= w * u; continue; }
        const Eigen::Vector2f c(x + w * u / 2, yc);
        const Eigen::Vector2f hb(w * u / 2 - 0.0008f, u / 2 - 0.0008f);
        const Eigen::Vector2f ht = hb - Eigen::Vector2f::Constant(0.0022f);
        append(m, frustum_box(c, hb, ht, slab, slab + cap));
        x += w * u;
      }
    }
  };
  place_block(main_rows, x_start);
  place_block(nav_rows, x_start + 15.5f * u);
  place_block(pad_rows, x_start + 19 * u);
  m.name = "keyboard";
  return m;
}

TriangleMesh mug() {
  constexpr float r_out = 0.040f, r_in = 0.0365f, h = 0.095f, floor = 0.007f;
  const std::vector<Eigen::Vector2f> outline = {
      {0.0f, 0.0f}, {r_out - 0.002f, 0.0f}, {r_out, 0.002f}, {r_out, h}, {r_in, h}, {r_in, floor}, {0.0f, floor}};
  TriangleMesh m = revolve(resample(outline, 0.005f), 64);
  // Handle: half a torus on the +x side, its capped ends 0.2 mm outside the wall.
  append(m, arc_tube(Eigen::Vector3f(r_out + 0.0002f, 0.0f, 0.052f), 0.02f, -kPi / 2, kPi / 2, 0.0045f, 32, 16));
  place_on_table(m);
  m.name = "mug";
  return m;
}

TriangleMesh pen() {
  constexpr float length = 0.14f, r = 0.005f;
  const std::vector<Eigen::Vector2f> outline = {{0.0f, 0.0f},       {0.0006f, 0.0f},   {r, 0.018f},
                                                {r, length - 0.003f}, {r - 0.0008f, length}, {0.0f, length}};
  TriangleMesh m = revolve(resample(outline, 0.005f), 24);
  // Axis z → −x (rotation about y by −90°: (x, y, z) → (−z, y, x)), so the tip (z = 0) ends at +x.
  for (auto& v : m.vertices) v = Eigen::Vector3f(-v.z(), v.y(), v.x());
  place_on_table(m);
  m.name = "pen";
  return m;
}

// ---- tools ----

TriangleMesh subdivide_long_edges(const TriangleMesh& mesh, float max_edge) {
  if (!(max_edge > 0)) throw std::invalid_argument("subdivide_long_edges: max_edge must be > 0");
  TriangleMesh m = mesh;
  const bool has_uv = m.uv.size() == m.vertices.size() && !m.uv.empty();
  const float max2 = max_edge * max_edge;
  for (int pass = 0;; ++pass) {
    if (pass > 64) throw std::logic_error("subdivide_long_edges: did not converge");
    // One midpoint per long undirected edge, shared by both triangles on it (keeps it watertight).
    std::unordered_map<std::uint64_t, int> mid;
    auto key = [](int a, int b) {
      return (static_cast<std::uint64_t>(std::min(a, b)) << 32) | static_cast<std::uint32_t>(std::max(a, b));
    };
    auto split = [&](int a, int b) -> int {
      if ((m.vertices[a] - m.vertices[b]).squaredNorm() <= max2) return -1;
      auto [it, inserted] = mid.try_emplace(key(a, b), static_cast<int>(m.vertices.size()));
      if (inserted) {
        m.vertices.push_back((m.vertices[a] + m.vertices[b]) * 0.5f);
        if (has_uv) m.uv.push_back((m.uv[a] + m.uv[b]) * 0.5f);
      }
      return it->second;
    };
    std::vector<Eigen::Vector3i> next;
    next.reserve(m.triangles.size());
    for (const auto& tri : m.triangles) {
      const int v[3] = {tri[0], tri[1], tri[2]};
      const int s[3] = {split(v[0], v[1]), split(v[1], v[2]), split(v[2], v[0])};  // s[k]: edge v[k]–v[k+1]
      const int n = (s[0] >= 0) + (s[1] >= 0) + (s[2] >= 0);
      if (n == 0) {
        next.push_back(tri);
      } else if (n == 3) {
        next.emplace_back(v[0], s[0], s[2]);
        next.emplace_back(v[1], s[1], s[0]);
        next.emplace_back(v[2], s[2], s[1]);
        next.emplace_back(s[0], s[1], s[2]);
      } else if (n == 1) {
        const int k = s[0] >= 0 ? 0 : (s[1] >= 0 ? 1 : 2);  // split edge v[k]–v[k+1]
        const int a = v[k], b = v[(k + 1) % 3], c = v[(k + 2) % 3], p = s[k];
        next.emplace_back(a, p, c);
        next.emplace_back(p, b, c);
      } else {
        const int k = s[0] < 0 ? 0 : (s[1] < 0 ? 1 : 2);  // the one edge not split: v[k]–v[k+1]
        const int a = v[k], b = v[(k + 1) % 3], c = v[(k + 2) % 3];
        const int pb = s[(k + 1) % 3], pc = s[(k + 2) % 3];  // midpoints of b–c and c–a
        next.emplace_back(pc, pb, c);
        // Quad a, b, pb, pc: cut along the shorter diagonal.
        if ((m.vertices[a] - m.vertices[pb]).squaredNorm() <= (m.vertices[b] - m.vertices[pc]).squaredNorm()) {
          next.emplace_back(a, b, pb);
          next.emplace_back(a, pb, pc);
        } else {
          next.emplace_back(a, b, pc);
          next.emplace_back(b, pb, pc);
        }
      }
    }
    const bool changed = !mid.empty();
    m.triangles = std::move(next);
    if (!changed) break;
  }
  return m;
}

namespace {

struct NamedShape {
  const char* name;
  TriangleMesh (*make)();
};

const NamedShape kShapes[] = {
    {"relief_map", relief_map},
    {"toy_car", toy_car},
    {"box_5x5x2", [] { return box(0.05f, 0.05f, 0.02f); }},
    {"box_3x3x2", [] { return box(0.03f, 0.03f, 0.02f); }},
    {"box_10x6x3", [] { return box(0.10f, 0.06f, 0.03f); }},
    {"rounded_box_6x4x3", [] { return rounded_box(0.06f, 0.04f, 0.03f, 0.006f); }},
    {"cylinder_4x6", [] { return cylinder(0.02f, 0.06f, 48); }},
    {"sphere_5", [] {
       TriangleMesh m = icosphere(0.025f, 3);
       place_on_table(m);
       return m;
     }},
    {"blob_small", [] { return blob(0.06f, 1); }},
    {"blob_medium", [] { return blob(0.10f, 2); }},
    {"keyboard", keyboard},
    {"mug", mug},
    {"pen", pen},
};

}  // namespace

std::vector<std::string> shape_names() {
  std::vector<std::string> names;
  for (const auto& s : kShapes) names.emplace_back(s.name);
  return names;
}

TriangleMesh make_shape(const std::string& name, float max_edge) {
  for (const auto& s : kShapes) {
    if (name != s.name) continue;
    TriangleMesh m = subdivide_long_edges(s.make(), max_edge);
    m.name = name;
    return m;
  }
  std::string known;
  for (const auto& s : kShapes) known += (known.empty() ? "" : ", ") + std::string(s.name);
  throw std::invalid_argument("unknown shape '" + name + "'; known shapes: " + known);
}

}  // namespace flowput::sim
