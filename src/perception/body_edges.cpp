#include "perception/body_edges.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace flowput::perception {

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
  state.assign(n, 0);
  for (const int p : kept_pixels)
    if (p >= 0 && static_cast<size_t>(p) < n) state[static_cast<size_t>(p)] = 1;
  for (const Cluster& b : bodies)
    for (const int p : b.pixels) state[static_cast<size_t>(p)] = 2;
  const int w = depth.width, h = depth.height;
  const float max2 = cfg.max_distance * cfg.max_distance;
  auto point = [&](size_t j) { return Eigen::Vector3f(T_table_camera * (rays[j] * depth.data[j])); };
  int added = 0;
  for (Cluster& body : bodies) {
    // Frontier: indices into the body's pixels whose neighbours are looked at in this ring.
    std::vector<std::int32_t>& frontier = scratch.frontier;
    std::vector<std::int32_t>& next = scratch.next;
    frontier.resize(body.pixels.size());
    for (size_t k = 0; k < frontier.size(); ++k) frontier[k] = static_cast<std::int32_t>(k);
    const size_t first_new = body.pixels.size();
    for (int ring = 0; ring < cfg.rings && !frontier.empty(); ++ring) {
      next.clear();
      for (const std::int32_t k : frontier) {
        const int pi = body.pixels[static_cast<size_t>(k)];
        const int x = pi % w, y = pi / w;
        // Inside the image with no neighbour left to look at (most of a body: its interior), the
        // loop below would skip all eight: skip them at once.
        if (x > 0 && y > 0 && x < w - 1 && y < h - 1) {
          const std::uint8_t* up = &state[static_cast<size_t>(pi - w - 1)];
          const std::uint8_t* row = &state[static_cast<size_t>(pi - 1)];
          const std::uint8_t* down = &state[static_cast<size_t>(pi + w - 1)];
          if (up[0] && up[1] && up[2] && row[0] && row[2] && down[0] && down[1] && down[2]) continue;
        }
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int xx = x + dx, yy = y + dy;
            if ((dx == 0 && dy == 0) || xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
            const size_t j = static_cast<size_t>(yy) * w + xx;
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
