#include "perception/body_edges.hpp"

#include "perception/scene_pixels.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

namespace flowput::perception {
namespace {
// The eight neighbours in row-major order (the order pixels are given back in).
constexpr int kRingDx[8] = {-1, 0, 1, -1, 1, -1, 0, 1};
constexpr int kRingDy[8] = {-1, -1, -1, 0, 0, 1, 1, 1};
}  // namespace

int attach_body_edges(const DepthImage& depth, const std::vector<Eigen::Vector3f>& rays, const Pose& T_table_camera, float height_threshold,
                      const std::vector<int>& kept_pixels, std::vector<Cluster>& bodies, const BodyEdgeConfig& cfg, BodyEdgeScratch& scratch,
                      const ObjectPointTest& object_point) {
  const size_t n = depth.size();
  if (rays.size() != n)
    throw std::invalid_argument("attach_body_edges: " + std::to_string(rays.size()) + " rays for a " + std::to_string(depth.width) + "×" +
                                std::to_string(depth.height) + " depth image");
  if (cfg.rings <= 0 || bodies.empty() || n == 0) return 0;
  // 0: not looked at yet, 1: kept by preprocess, of no use (no depth, the table) or looked at and
  // left out, 2: a body's, 3: a body's, given back in the current ring (counts from the next).
  std::vector<std::uint8_t>& state = scratch.state;
  state.assign(n + 4, 0);  // + 4: the 4-byte reads of a neighbourhood's rows below
  for (const int p : kept_pixels)
    if (p >= 0 && static_cast<size_t>(p) < n) state[static_cast<size_t>(p)] = 1;
  for (const Cluster& b : bodies)
    for (const int p : b.pixels) state[static_cast<size_t>(p)] = 2;
  const int w = depth.width, h = depth.height;
  const float max2 = cfg.max_distance * cfg.max_distance;
  auto point = [&](size_t j) { return Eigen::Vector3f(T_table_camera * (rays[j] * depth.data[j])); };
  // Whether any of the 3 × 3 pixels around interior pixel i is still 0 (not looked at): the
  // three bytes of each row in one 4-byte word, a zero byte found by the usual word trick
  // (exact: states are below 0x80). Inside a body, none is: skipped with three loads.
  const std::uint8_t* S = state.data();
  auto any_unlooked = [S, w](size_t i) {
    auto zero_byte = [](const std::uint8_t* p) {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      v |= 0xff000000u;  // the fourth byte is not a neighbour
      return (v - 0x01010101u) & ~v & 0x80808080u;
    };
    return (zero_byte(S + i - static_cast<size_t>(w) - 1) | zero_byte(S + i - 1) | zero_byte(S + i + static_cast<size_t>(w) - 1)) != 0;
  };
  int added = 0;
  RowCursor at(w);
  for (Cluster& body : bodies) {
    // Frontier: indices into the body's pixels whose neighbours are looked at in this ring (in
    // the first ring all of them, 0 … first_new − 1, walked without a list).
    std::vector<std::int32_t>& frontier = scratch.frontier;
    std::vector<std::int32_t>& next = scratch.next;
    frontier.clear();
    const size_t first_new = body.pixels.size();
    for (int ring = 0; ring < cfg.rings && (ring == 0 ? first_new > 0 : !frontier.empty()); ++ring) {
      next.clear();
      const size_t count = ring == 0 ? first_new : frontier.size();
      for (size_t f = 0; f < count; ++f) {
        const std::int32_t k = ring == 0 ? static_cast<std::int32_t>(f) : frontier[f];
        const int pi = body.pixels[static_cast<size_t>(k)];
        int x, y;
        at.locate(pi, x, y);  // a body's pixels are in image order: no division per pixel
        // Most body pixels have no neighbour left to look at: off the image border, their eight
        // neighbours' states are read without bounds tests (same order as with them).
        const bool interior = x > 0 && y > 0 && x + 1 < w && y + 1 < h;
        if (interior && !any_unlooked(static_cast<size_t>(pi))) continue;
        for (int d = 0; d < 8; ++d) {
          const int xx = x + kRingDx[d], yy = y + kRingDy[d];
          if (!interior && (xx < 0 || yy < 0 || xx >= w || yy >= h)) continue;
          const size_t j = static_cast<size_t>(pi + kRingDy[d] * w + kRingDx[d]);
          if (state[j] != 0) continue;
          state[j] = 1;  // settled here, either way
          const float z = depth.data[j];
          if (!(z > 0.0f) || !(z < std::numeric_limits<float>::infinity())) continue;
          const Eigen::Vector3f q = point(j);
          if (!(q.z() > height_threshold)) continue;  // the table, as preprocess's step 1 says
          // Its body neighbours (of the rings before) within max_distance.
          int near = 0;
          for (int ey = -1; ey <= 1 && near < cfg.min_body_neighbours; ++ey)
            for (int ex = -1; ex <= 1 && near < cfg.min_body_neighbours; ++ex) {
              const int ux = xx + ex, uy = yy + ey;
              if ((ex == 0 && ey == 0) || ux < 0 || uy < 0 || ux >= w || uy >= h) continue;
              const size_t u = static_cast<size_t>(uy) * w + ux;
              if (state[u] != 2) continue;
              const Eigen::Vector3f pu = point(u);
              near += (pu - q).squaredNorm() < max2 && !(object_point && object_point(pu));
            }
          if (near < cfg.min_body_neighbours) continue;
          state[j] = 3;
          next.push_back(static_cast<std::int32_t>(body.pixels.size()));
          body.pixels.push_back(static_cast<int>(j));
          body.points_table.push_back(q);
          body.bounds_table.extend(q);
          ++added;
        }
      }
      for (size_t k = first_new; k < body.pixels.size(); ++k) state[static_cast<size_t>(body.pixels[k])] = 2;
      std::swap(frontier, next);
    }
  }
  return added;
}

}  // namespace flowput::perception
