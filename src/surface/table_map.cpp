#include "surface/table_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "core/error.hpp"

namespace flowput::surface {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

std::string size_text(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

// Distorted pixel of a camera-frame point (CameraModel::distort_normalized in float, inlined:
// it runs for every cell of every frame).
struct Projector {
  float fx, fy, cx, cy, k1, k2, k3, p1, p2;
  bool distorted;
  explicit Projector(const CameraModel& c)
      : fx(float(c.fx)), fy(float(c.fy)), cx(float(c.cx)), cy(float(c.cy)), k1(float(c.distortion.k1)),
        k2(float(c.distortion.k2)), k3(float(c.distortion.k3)), p1(float(c.distortion.p1)), p2(float(c.distortion.p2)),
        distorted(!c.distortion.is_zero()) {}
  bool operator()(const Eigen::Vector3f& p, float& u, float& v) const {
    if (p.z() <= 1e-6f) return false;
    float x = p.x() / p.z(), y = p.y() / p.z();
    if (distorted) {
      const float r2 = x * x + y * y;
      const float radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
      const float xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
      const float yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
      x = xd, y = yd;
    }
    u = fx * x + cx;
    v = fy * y + cy;
    return true;
  }
};

}  // namespace

TableMapper::TableMapper(const TableGrid& grid, const CameraModel& camera, const Pose& T_table_camera, const TableMapConfig& cfg)
    : grid_(grid), camera_(camera), cfg_(cfg) {
  try {
    camera.validate("TableMapper");
  } catch (const std::invalid_argument& e) {
    throw InputError("TableMapper", e.what());
  }
  if (grid.cols <= 0 || grid.rows <= 0 || !(grid.cell > 0))
    throw InputError("TableMapper", "empty table grid (" + size_text(grid.cols, grid.rows) + " cells of " +
                                        std::to_string(grid.cell) + " m)");
  if (!(cfg.max_height > cfg.ground_band) || !(cfg.ground_band > 0) || cfg.fill_radius < 0)
    throw InputError("TableMapConfig", "need 0 < ground_band < max_height and fill_radius >= 0");
  centre_table_ = T_table_camera.translation();
  const Pose T_camera_table = T_table_camera.inverse();
  up_camera_ = T_camera_table.linear() * Eigen::Vector3f::UnitZ();
  const int W = camera.width, H = camera.height;
  ray_table_.resize(static_cast<size_t>(W) * H);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u)
      ray_table_[static_cast<size_t>(v) * W + u] = T_table_camera.linear() * camera.pixel_ray(u, v).cast<float>();
  const Projector proj(camera);
  const size_t n = static_cast<size_t>(grid.cols) * grid.rows;
  ground_camera_.resize(n);
  lookup_.assign(n, CellLookup{});
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.cols; ++c) {
      const size_t i = static_cast<size_t>(r) * grid.cols + c;
      const Eigen::Vector2f xy = grid.centre(c, r);
      ground_camera_[i] = T_camera_table * Eigen::Vector3f(xy.x(), xy.y(), 0.0f);
      float u = 0, v = 0;
      if (!proj(ground_camera_[i], u, v)) continue;
      CellLookup& L = lookup_[i];
      const int iu = static_cast<int>(std::lround(u)), iv = static_cast<int>(std::lround(v));
      if (iu >= 0 && iv >= 0 && iu < W && iv < H) {
        L.depth_pixel = iv * W + iu;
        // The other pixels of the 2x2 neighbourhood towards the ground point, for dropouts.
        const int su = u >= static_cast<float>(iu) ? 1 : -1, sv = v >= static_cast<float>(iv) ? 1 : -1;
        const int cand[3][2] = {{iu + su, iv}, {iu, iv + sv}, {iu + su, iv + sv}};
        for (int k = 0; k < 3; ++k)
          if (cand[k][0] >= 0 && cand[k][1] >= 0 && cand[k][0] < W && cand[k][1] < H) L.alt[k] = cand[k][1] * W + cand[k][0];
      }
      // The derivative along the height by a central difference over ±1 cm.
      float u1 = 0, v1 = 0, u2 = 0, v2 = 0;
      constexpr float kDh = 0.01f;
      if (!proj(ground_camera_[i] + kDh * up_camera_, u1, v1) || !proj(ground_camera_[i] - kDh * up_camera_, u2, v2)) continue;
      L.u = u;
      L.v = v;
      L.du = (u1 - u2) / (2 * kDh);
      L.dv = (v1 - v2) / (2 * kDh);
    }
}

TableMap TableMapper::build(const DepthImage& depth, const ColorImage& color, const IrImage& ir, std::span<const float> table_height) {
  TableMap m;
  build(depth, color, ir, m, table_height);
  return m;
}

void TableMapper::build(const DepthImage& depth, const ColorImage& color, const IrImage& ir, TableMap& out,
                        std::span<const float> table_height) {
  const int W = camera_.width, H = camera_.height;
  const std::string cam = size_text(W, H);
  if (depth.empty()) throw InputError("build_table_map", "depth image is empty");
  if (color.empty()) throw InputError("build_table_map", "colour image is empty");
  if (depth.width != W || depth.height != H)
    throw InputError("build_table_map", "depth image is " + size_text(depth.width, depth.height) + ", the camera " + cam);
  if (color.width != W || color.height != H)
    throw InputError("build_table_map", "colour image is " + size_text(color.width, color.height) + ", the camera " + cam +
                                            " (it must be registered to the depth camera)");
  const bool have_ir = !ir.empty();
  if (have_ir && (ir.width != W || ir.height != H))
    throw InputError("build_table_map", "IR image is " + size_text(ir.width, ir.height) + ", the camera " + cam);
  if (depth.data.size() != static_cast<size_t>(W) * H || color.data.size() != depth.data.size() ||
      (have_ir && ir.data.size() != depth.data.size()))
    throw InputError("build_table_map", "an image's buffer does not match its width x height");
  if (!table_height.empty() && table_height.size() != depth.data.size())
    throw InputError("build_table_map", "the table model has " + std::to_string(table_height.size()) + " pixels, the camera " +
                                            std::to_string(depth.data.size()) + " (" + cam + ")");
  const bool have_table = !table_height.empty();
  // The table's own height above the plane at depth pixel p (0: the plane is the table).
  auto table_at = [&](size_t p) { return have_table ? table_height[p] : 0.0f; };

  const int cols = grid_.cols, rows = grid_.rows;
  out.grid = grid_;
  out.color.create(rows, cols);
  out.ir.create(rows, cols);
  out.height.create(rows, cols);
  out.seen.create(rows, cols);
  splat_.create(rows, cols);
  splat_.setTo(kNaN);

  // 2. Elevated points, splatted (highest wins).
  const float band = cfg_.ground_band, top = cfg_.max_height, inv_cell = 1.0f / grid_.cell;
  const float y_max = grid_.y_max();
  for (size_t p = 0; p < depth.data.size(); ++p) {
    const float z = depth.data[p];
    if (!(z > 0)) continue;
    const Eigen::Vector3f q = centre_table_ + z * ray_table_[p];
    const float hq = q.z() - table_at(p);  // above the table there
    if (!(hq > band) || hq > top) continue;
    const int c = static_cast<int>(std::floor((q.x() - grid_.x_min) * inv_cell));
    const int r = static_cast<int>(std::floor((y_max - q.y()) * inv_cell));
    if (c < 0 || r < 0 || c >= cols || r >= rows) continue;
    float& s = splat_(r, c);
    if (!(s >= hq)) s = hq;
  }

  // 1. Ground look-up, and the splats' hole filling where the ground was not seen.
  // height < band: bare table; NaN + flag: see below.
  const Projector proj(camera_);
  const int fr = cfg_.fill_radius;
  for (int r = 0; r < rows; ++r) {
    float* hrow = out.height.ptr<float>(r);
    float* irow = out.ir.ptr<float>(r);
    cv::Vec3b* crow = out.color.ptr<cv::Vec3b>(r);
    std::uint8_t* srow = out.seen.ptr<std::uint8_t>(r);
    const float* sprow = splat_.ptr<float>(r);
    for (int c = 0; c < cols; ++c) {
      const size_t i = static_cast<size_t>(r) * cols + c;
      const CellLookup& L = lookup_[i];
      float h = kNaN;
      bool seen = false;
      bool ground = false, no_depth = false;
      if (L.depth_pixel >= 0) {
        // The nearest pixel; when it has no measurement (a dropout), the others of its 2×2
        // neighbourhood towards the ground point, so that single dropouts leave no hole.
        no_depth = true;
        for (int k = -1; k < 3; ++k) {
          const int qp = k < 0 ? L.depth_pixel : L.alt[k];
          if (qp < 0) continue;
          const float z = depth.data[static_cast<size_t>(qp)];
          if (!(z > 0)) continue;
          no_depth = false;
          const float hz = centre_table_.z() + z * ray_table_[static_cast<size_t>(qp)].z() - table_at(static_cast<size_t>(qp));
          ground = std::abs(hz) <= band;
          if (ground) h = hz;
          break;
        }
      }
      if (sprow[c] == sprow[c]) {  // a direct splat: something above the table here
        h = sprow[c];
        seen = true;
      } else if (ground) {
        seen = true;
      } else {
        // Fill a hole between splats (the grid is finer than the camera's pixels): a cell with a
        // splat on both sides along a row, a column or a diagonal, within fill_radius cells.
        // One-sided neighbours (the object's rim, the shadow behind it) are not filled.
        float best = kNaN;
        static constexpr int kDirs[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}};
        for (const auto& d : kDirs) {
          float side[2] = {kNaN, kNaN};
          for (int s = 0; s < 2; ++s) {
            const int sgn = s == 0 ? 1 : -1;
            for (int k = 1; k <= fr; ++k) {
              const int rr = r + sgn * k * d[1], cc = c + sgn * k * d[0];
              if (rr < 0 || rr >= rows || cc < 0 || cc >= cols) break;
              const float v = splat_(rr, cc);
              if (v == v) {
                side[s] = v;
                break;
              }
            }
          }
          if (side[0] == side[0] && side[1] == side[1]) {
            const float v = std::max(side[0], side[1]);
            if (!(best >= v)) best = v;
          }
        }
        if (best == best) {
          h = best;
          seen = true;
        } else if (no_depth) {
          seen = true;  // colour seen, height unknown
        }
      }
      if (!seen) {
        hrow[c] = kNaN;
        irow[c] = kNaN;
        crow[c] = cv::Vec3b(0, 0, 0);
        srow[c] = 0;
        continue;
      }
      // 3. Appearance where the surface point projects: a bare-table cell at its precomputed
      // ground sample (z = 0), anything above the table projected at its height. The point's
      // table-frame z is its height plus the table's own there (at the cell's ground pixel).
      const float t = L.depth_pixel >= 0 ? table_at(static_cast<size_t>(L.depth_pixel)) : 0.0f;
      float u = 0, v = 0;
      bool in = false;
      if (ground || !(h == h)) {
        const float hh = (h == h ? h : 0.0f) + t;
        u = L.u + hh * L.du;
        v = L.v + hh * L.dv;
        in = L.u >= 0 && u >= 0 && v >= 0 && u <= W - 1 && v <= H - 1;
      } else {
        const Eigen::Vector3f pc = ground_camera_[i] + (h + t) * up_camera_;
        in = proj(pc, u, v) && u >= 0 && v >= 0 && u <= W - 1 && v <= H - 1;
      }
      if (!in) {
        hrow[c] = kNaN;
        irow[c] = kNaN;
        crow[c] = cv::Vec3b(0, 0, 0);
        srow[c] = 0;
        continue;
      }
      const int u0 = std::min(static_cast<int>(u), W - 2), v0 = std::min(static_cast<int>(v), H - 2);
      const float a = u - static_cast<float>(u0), b = v - static_cast<float>(v0);
      const size_t p00 = static_cast<size_t>(v0) * W + u0;
      const float w00 = (1 - a) * (1 - b), w10 = a * (1 - b), w01 = (1 - a) * b, w11 = a * b;
      const size_t p10 = p00 + 1, p01 = p00 + W, p11 = p01 + 1;
      const Rgb8 &c00 = color.data[p00], &c10 = color.data[p10], &c01 = color.data[p01], &c11 = color.data[p11];
      auto mix = [&](std::uint8_t x00, std::uint8_t x10, std::uint8_t x01, std::uint8_t x11) {
        return static_cast<std::uint8_t>(std::clamp(w00 * x00 + w10 * x10 + w01 * x01 + w11 * x11 + 0.5f, 0.0f, 255.0f));
      };
      crow[c] = cv::Vec3b(mix(c00.r, c10.r, c01.r, c11.r), mix(c00.g, c10.g, c01.g, c11.g), mix(c00.b, c10.b, c01.b, c11.b));
      irow[c] = have_ir ? w00 * ir.data[p00] + w10 * ir.data[p10] + w01 * ir.data[p01] + w11 * ir.data[p11] : kNaN;
      hrow[c] = h;
      srow[c] = 255;
    }
  }
}

TableMap build_table_map(const TableGrid& grid, const DepthImage& depth, const ColorImage& color, const IrImage& ir,
                         const CameraModel& camera, const Pose& T_table_camera, const TableMapConfig& cfg,
                         std::span<const float> table_height) {
  TableMapper mapper(grid, camera, T_table_camera, cfg);
  return mapper.build(depth, color, ir, table_height);
}

}  // namespace flowput::surface
