#include "perception/table_model.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "core/depth_cloud.hpp"
#include "core/error.hpp"
#include "core/point_set.hpp"

namespace flowput::perception {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr char kMagic[8] = {'F', 'P', 'T', 'A', 'B', 'L', 'E', '1'};
constexpr int kSampleStride = 4;  // pixels between the samples of the plane fits (each direction)

bool valid_depth(float z) { return z > 0.0f && z < std::numeric_limits<float>::infinity(); }

std::string percent(double share) {
  std::ostringstream s;
  s.precision(3);
  s << 100.0 * share << " %";
  return s.str();
}

// The camera-frame points of every kSampleStride-th pixel of a depth image (valid depth only).
PointSet sample_points(const DepthImage& depth, const std::vector<Eigen::Vector3f>& rays) {
  PointSet set;
  std::vector<Eigen::Vector3f>& pts = set.points;
  for (int y = 0; y < depth.height; y += kSampleStride)
    for (int x = 0; x < depth.width; x += kSampleStride) {
      const size_t i = static_cast<size_t>(y) * depth.width + x;
      if (valid_depth(depth.data[i])) pts.push_back(rays[i] * depth.data[i]);
    }
  return set;
}

// `mask` grown by r pixels in x and y (a square of side 2r + 1): two passes of a running
// distance to the nearest set pixel, first along the rows, then along the columns.
void grow_mask(std::vector<std::uint8_t>& mask, int w, int h, int r) {
  std::vector<std::uint8_t> rows(mask.size(), 0);
  for (int y = 0; y < h; ++y) {
    const size_t row = static_cast<size_t>(y) * w;
    for (int x = 0, last = -r - 1; x < w; ++x) {  // left to right: a set pixel at most r to the left
      if (mask[row + x]) last = x;
      rows[row + x] = x - last <= r;
    }
    for (int x = w - 1, last = w + r; x >= 0; --x) {  // right to left
      if (mask[row + x]) last = x;
      rows[row + x] |= last - x <= r;
    }
  }
  for (int x = 0; x < w; ++x) {
    for (int y = 0, last = -r - 1; y < h; ++y) {
      if (rows[static_cast<size_t>(y) * w + x]) last = y;
      mask[static_cast<size_t>(y) * w + x] = y - last <= r;
    }
    for (int y = h - 1, last = h + r; y >= 0; --y) {
      if (rows[static_cast<size_t>(y) * w + x]) last = y;
      mask[static_cast<size_t>(y) * w + x] |= last - y <= r;
    }
  }
}

// Median of the finite values (NaN when none); reorders `v`.
float median_of(std::vector<float>& v) {
  if (v.empty()) return kNaN;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

const char* to_string(TableState s) {
  switch (s) {
    case TableState::none: return "none";
    case TableState::learning: return "learning";
    case TableState::ready: return "ready";
  }
  return "?";
}

std::string ImageRegion::describe() const {
  if (empty()) return "none";
  std::ostringstream s;
  s << percent(share) << " of the image, within pixels x " << x0 << "–" << x1 - 1 << ", y " << y0 << "–" << y1 - 1;
  return s.str();
}

TableModel::TableModel(const CameraModel& camera, TableModelConfig cfg) : camera_(camera), cfg_(cfg), rays_(pixel_rays(camera)) {
  cfg_.learn_frames = std::max(cfg_.learn_frames, 1);
  cfg_.cell_px = std::max(cfg_.cell_px, 2);
  cfg_.update_row_stride = std::max(cfg_.update_row_stride, 1);
  reset();
}

void TableModel::reset() {
  const size_t n = rays_.size();
  depth_.assign(n, kNaN);
  var_.assign(n, cfg_.fill_sigma * cfg_.fill_sigma);
  seen_.assign(n, 0);
  sum_.assign(n, 0.0);
  sum_sq_.assign(n, 0.0);
  count_.assign(n, 0);
  smooth_sum_.assign(n, 0.0);
  smooth_count_.assign(n, 0);
  heights_.clear();
  frames_seen_ = 0, moved_in_row_ = 0, since_refine_ = 0, status_age_ = 0;
  status_.state = TableState::none;
  status_.ok = false;
  status_.frames = 0;
}

float TableModel::sigma(size_t pixel) const { return std::sqrt(var_[pixel]); }

std::span<const float> TableModel::heights() const { return heights_; }

// up · ray per pixel and the camera height term: the same expression preprocess uses for its
// heights, so that height − heights() is the per-pixel difference (z − table depth) · up · ray.
void TableModel::set_plane(const Pose& T_table_camera) {
  const Eigen::Matrix3f R = T_table_camera.linear();
  const float ux = R(2, 0), uy = R(2, 1), uz = R(2, 2);
  up0_ = T_table_camera.translation().z();
  up_dot_.resize(rays_.size());
  for (size_t i = 0; i < rays_.size(); ++i) up_dot_[i] = ux * rays_[i].x() + uy * rays_[i].y() + uz * rays_[i].z();
  have_plane_ = true;
  compute_heights();
}

// heights() from the model and the plane; left empty while the model holds nothing.
void TableModel::compute_heights() {
  if (!have_plane_ || std::none_of(depth_.begin(), depth_.end(), [](float z) { return std::isfinite(z); })) {
    heights_.clear();
    return;
  }
  heights_.resize(rays_.size());
  for (size_t i = 0; i < rays_.size(); ++i) heights_[i] = std::isfinite(depth_[i]) ? depth_[i] * up_dot_[i] + up0_ : 0.0f;
}

// The coarse table of one frame: per cell the cell_quantile of the heights within max_warp of
// the plane, cells above the median of their 5 × 5 neighbourhood by cell_outlier dropped
// (covered by an object), empty cells filled from their neighbours, interpolated per pixel
// between the cell centres. NaN everywhere when no cell holds table.
void TableModel::coarse_table(const DepthImage& depth, std::vector<float>& out) const {
  const int w = depth.width, h = depth.height, c = cfg_.cell_px;
  const int nx = (w + c - 1) / c, ny = (h + c - 1) / c;
  std::vector<float> cell(static_cast<size_t>(nx) * ny, kNaN), values;
  values.reserve(static_cast<size_t>(c) * c);
  for (int cy = 0; cy < ny; ++cy)
    for (int cx = 0; cx < nx; ++cx) {
      values.clear();
      int pixels = 0;
      for (int y = cy * c; y < std::min(h, (cy + 1) * c); y += 2)  // every other pixel and row: a quantile of 64
        for (int x = cx * c; x < std::min(w, (cx + 1) * c); x += 2) {
          ++pixels;
          const size_t i = static_cast<size_t>(y) * w + x;
          const float z = depth.data[i];
          if (!valid_depth(z)) continue;
          const float ht = z * up_dot_[i] + up0_;
          if (std::abs(ht) < cfg_.max_warp) values.push_back(ht);
        }
      if (values.empty() || static_cast<float>(values.size()) < cfg_.cell_min_share * static_cast<float>(pixels)) continue;
      const size_t k = std::min(values.size() - 1, static_cast<size_t>(cfg_.cell_quantile * static_cast<float>(values.size())));
      std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
      cell[static_cast<size_t>(cy) * nx + cx] = values[k];
    }
  // Covered cells: an object lower than max_warp over a whole cell lifts it above its neighbours.
  std::vector<float> kept = cell, around;
  for (int cy = 0; cy < ny; ++cy)
    for (int cx = 0; cx < nx; ++cx) {
      const float v = cell[static_cast<size_t>(cy) * nx + cx];
      if (!std::isfinite(v)) continue;
      around.clear();
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
          const int xx = cx + dx, yy = cy + dy;
          if (xx < 0 || yy < 0 || xx >= nx || yy >= ny) continue;
          const float u = cell[static_cast<size_t>(yy) * nx + xx];
          if (std::isfinite(u)) around.push_back(u);
        }
      if (v - median_of(around) > cfg_.cell_outlier) kept[static_cast<size_t>(cy) * nx + cx] = kNaN;
    }
  // Fill the empty cells from their filled 8-neighbours, ring by ring (the surrounding table).
  cell = kept;
  for (bool missing = true, grew = true; missing && grew;) {
    missing = grew = false;
    std::vector<float> next = cell;
    for (int cy = 0; cy < ny; ++cy)
      for (int cx = 0; cx < nx; ++cx) {
        if (std::isfinite(cell[static_cast<size_t>(cy) * nx + cx])) continue;
        double s = 0;
        int k = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int xx = cx + dx, yy = cy + dy;
            if (xx < 0 || yy < 0 || xx >= nx || yy >= ny) continue;
            const float u = cell[static_cast<size_t>(yy) * nx + xx];
            if (std::isfinite(u)) s += u, ++k;
          }
        if (k > 0) next[static_cast<size_t>(cy) * nx + cx] = static_cast<float>(s / k), grew = true;
        else missing = true;
      }
    cell.swap(next);
  }
  // Bilinear between the cell centres, extrapolated linearly beyond the outer centres (a tilted
  // table stays a plane up to the image's edge).
  out.assign(depth.size(), kNaN);
  auto at = [&](int cx, int cy) { return cell[static_cast<size_t>(std::clamp(cy, 0, ny - 1)) * nx + std::clamp(cx, 0, nx - 1)]; };
  for (int y = 0; y < h; ++y) {
    const float fy = (static_cast<float>(y) + 0.5f) / static_cast<float>(c) - 0.5f;
    const int y0 = std::clamp(static_cast<int>(std::floor(fy)), 0, std::max(ny - 2, 0));
    const float ty = ny > 1 ? fy - static_cast<float>(y0) : 0.0f;
    for (int x = 0; x < w; ++x) {
      const float fx = (static_cast<float>(x) + 0.5f) / static_cast<float>(c) - 0.5f;
      const int x0 = std::clamp(static_cast<int>(std::floor(fx)), 0, std::max(nx - 2, 0));
      const float tx = nx > 1 ? fx - static_cast<float>(x0) : 0.0f;
      const float top = (1 - tx) * at(x0, y0) + tx * at(x0 + 1, y0);
      const float bottom = (1 - tx) * at(x0, y0 + 1) + tx * at(x0 + 1, y0 + 1);
      out[static_cast<size_t>(y) * w + x] = (1 - ty) * top + ty * bottom;
    }
  }
}

// One frame of learning: the pixels within [-learn_below, learn_above] of the coarse table are
// table; the model is their average so far, the coarse table where none was seen.
void TableModel::learn_frame(const DepthImage& depth) {
  std::vector<float> coarse;
  coarse_table(depth, coarse);
  // Raised: above the coarse table by learn_raised or more (an object, a hand) with a raised
  // 4-neighbour (a lone noisy or flying pixel is not an object). Pixels within
  // learn_clearance_px of one are not learned in this frame: the lowest millimetres of an
  // object's sides and of a fingertip near the table lie inside the band next to them.
  const int w = depth.width, h = depth.height;
  std::vector<std::uint8_t> high(depth.size(), 0), raised(depth.size(), 0);
  for (size_t i = 0; i < depth.size(); ++i) {
    const float z = depth.data[i];
    if (valid_depth(z) && std::isfinite(coarse[i])) high[i] = z * up_dot_[i] + up0_ - coarse[i] >= cfg_.learn_raised;
  }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t i = static_cast<size_t>(y) * w + x;
      raised[i] = high[i] && ((x > 0 && high[i - 1]) || (x + 1 < w && high[i + 1]) || (y > 0 && high[i - static_cast<size_t>(w)]) ||
                              (y + 1 < h && high[i + static_cast<size_t>(w)]));
    }
  if (cfg_.learn_clearance_px > 0) grow_mask(raised, w, h, cfg_.learn_clearance_px);
  for (size_t i = 0; i < depth.size(); ++i) {
    const float z = depth.data[i];
    if (raised[i] || !valid_depth(z) || !std::isfinite(coarse[i])) continue;
    const float e = z * up_dot_[i] + up0_ - coarse[i];
    if (e > -cfg_.learn_below && count_[i] < 0xffff) sum_[i] += z, sum_sq_[i] += static_cast<double>(z) * z, ++count_[i];
  }
  ++frames_seen_;
  // Summed as depths along the rays: the plane (and so the heights) may be refitted between frames.
  for (size_t i = 0; i < depth.size(); ++i)
    if (std::isfinite(coarse[i]) && std::abs(up_dot_[i]) > 1e-6f) smooth_sum_[i] += (coarse[i] - up0_) / up_dot_[i], ++smooth_count_[i];
  // The table per pixel: the smooth table (the coarse tables averaged over the frames, at the
  // learned pixels' level: a cell's low quantile lies below its mean by about half the noise)
  // plus each pixel's own difference from it, shrunk by how much of that difference is noise
  // (a Wiener factor v_b / (v_b + σ²/n), v_b the fixed per-pixel bias's variance over the image).
  // On a flat table with white noise v_b ≈ 0 and the model is the smooth table (no per-pixel
  // noise added to the heights); a real camera's fixed bias field is kept where it stands out.
  const float min_var = cfg_.min_sigma * cfg_.min_sigma, fill_var = cfg_.fill_sigma * cfg_.fill_sigma;
  auto smooth_at = [&](size_t i) { return smooth_count_[i] ? static_cast<float>(smooth_sum_[i] / smooth_count_[i]) * up_dot_[i] + up0_ : kNaN; };
  auto mean_height = [&](size_t i) { return static_cast<float>(sum_[i] / count_[i]) * up_dot_[i] + up0_; };
  auto pixel_var = [&](size_t i) {  // the noise of one frame at the pixel; fewer than three frames: the fill-in's
    const double mean = sum_[i] / count_[i];
    return count_[i] >= 3 ? std::max(min_var, static_cast<float>(sum_sq_[i] / count_[i] - mean * mean)) : fill_var;
  };
  std::vector<float> diffs;
  for (size_t i = 0; i < depth.size(); i += kSampleStride)
    if (count_[i] > 0 && std::isfinite(smooth_at(i))) diffs.push_back(mean_height(i) - smooth_at(i));
  const float offset = diffs.empty() ? 0.0f : median_of(diffs);
  double r2 = 0, noise = 0;
  int n = 0;
  for (size_t i = 0; i < depth.size(); i += kSampleStride) {
    if (count_[i] < 3 || !std::isfinite(smooth_at(i))) continue;
    const float r = mean_height(i) - smooth_at(i) - offset;
    if (std::abs(r) > cfg_.learn_above) continue;  // not table at this level (an edge, a flying pixel)
    r2 += static_cast<double>(r) * r, noise += pixel_var(i) / count_[i], ++n;
  }
  const float bias_var = n > 0 ? static_cast<float>(std::max(0.0, (r2 - noise) / n)) : 0.0f;
  bias_var_ = bias_var;
  for (size_t i = 0; i < depth.size(); ++i) {
    const float smooth = smooth_at(i);
    if (!std::isfinite(smooth) || std::abs(up_dot_[i]) < 1e-6f) {
      depth_[i] = kNaN;
      seen_[i] = 0;
      continue;
    }
    float height = smooth + offset;
    if (count_[i] > 0) {
      var_[i] = pixel_var(i);
      const float noise_i = var_[i] / count_[i];
      height += bias_var / (bias_var + noise_i) * (mean_height(i) - height);
      seen_[i] = 1;
    } else {
      var_[i] = fill_var;
      seen_[i] = 0;
    }
    depth_[i] = (height - up0_) / up_dot_[i];
  }
  compute_heights();
}

// Whether the frame is deeper than the learned table by moved_distance at more than moved_share
// of the sampled learned pixels: nothing stands under a table, so the camera (or table) moved.
bool TableModel::moved(const DepthImage& depth) const {
  int seen = 0, deeper = 0;
  for (int y = 0; y < depth.height; y += 2 * kSampleStride)
    for (int x = 0; x < depth.width; x += 2 * kSampleStride) {
      const size_t i = static_cast<size_t>(y) * depth.width + x;
      const float z = depth.data[i];
      if (!seen_[i] || !valid_depth(z)) continue;
      ++seen;
      deeper += (z - depth_[i]) * -up_dot_[i] > cfg_.moved_distance;  // height below the table (up · ray < 0)
    }
  return seen > 0 && static_cast<float>(deeper) > cfg_.moved_share * static_cast<float>(seen);
}

// The plane refitted to the learned table (every kSampleStride-th pixel), and the caller's table
// pose corrected onto it.
void TableModel::refine_plane(std::optional<Pose>& T_table_camera) {
  since_refine_ = 0;
  std::vector<Eigen::Vector3f> pts;
  for (int y = 0; y < camera_.height; y += kSampleStride)
    for (int x = 0; x < camera_.width; x += kSampleStride) {
      const size_t i = static_cast<size_t>(y) * camera_.width + x;
      if (seen_[i]) pts.push_back(rays_[i] * depth_[i]);
    }
  const Pose T_camera_table = T_table_camera->inverse();
  TablePlaneConfig pc;
  pc.inlier_band = cfg_.plane_inlier_band;
  pc.min_points = 100;
  const TablePlaneFit fit = refit_table_plane(pts, Plane::from_pose(T_camera_table), pc);
  if (!fit.ok) return;
  const Pose T_new = correct_table_pose(T_camera_table, fit.plane_camera);
  const Eigen::Vector3f z_old = T_camera_table.linear().col(2), z_new = T_new.linear().col(2);
  status_.plane_correction_deg = static_cast<float>(std::acos(std::clamp(z_old.dot(z_new), -1.0f, 1.0f)) * 180.0 / M_PI);
  status_.plane_correction_m = (T_new.translation() - T_camera_table.translation()).norm();
  // A correction below 0.05 mm and 0.005° is left alone: the table frame stays put. Once learned,
  // below plane_refine_min_m and plane_refine_min_deg: a refit's noise does not move the table
  // frame (and everything kept in it, e.g. a server's table map) every plane_refine_every frames;
  // a real drift or tilt grows until it is corrected.
  const bool learned = status_.state == TableState::ready;
  const float min_m = learned ? cfg_.plane_refine_min_m : 5e-5f, min_deg = learned ? cfg_.plane_refine_min_deg : 0.005f;
  if (status_.plane_correction_m < min_m && status_.plane_correction_deg < min_deg) return;
  T_table_camera = T_new.inverse();
  set_plane(*T_table_camera);
}

const TableStatus& TableModel::observe(const DepthImage& depth, std::optional<Pose>& T_table_camera) {
  if (depth.width != camera_.width || depth.height != camera_.height)
    throw std::invalid_argument("table model: a " + std::to_string(depth.width) + "×" + std::to_string(depth.height) +
                                " depth image for a " + std::to_string(camera_.width) + "×" + std::to_string(camera_.height) + " camera");
  status_.message.clear();
  size_t valid = 0;
  for (const float z : depth.data) valid += valid_depth(z);
  status_.valid_share = depth.size() ? static_cast<float>(valid) / static_cast<float>(depth.size()) : 0.0f;
  if (status_.valid_share < cfg_.min_valid_share) {
    // The model (if any) stays as it is: what was learned still holds where there is depth.
    update_status(nullptr);
    status_.message = "depth mostly invalid: only " + percent(status_.valid_share) + " of the pixels have depth (need " +
                      percent(cfg_.min_valid_share) + "); the table is not learned from this frame" +
                      (status_.ok ? "" : "; unmodelled: " + status_.unmodelled.describe());
    return status_;
  }
  if (!T_table_camera) {
    const TablePlaneFit fit = fit_table_plane(sample_points(depth, rays_));
    if (!fit.ok) {
      update_status(nullptr);
      status_.message = "no table: no plane in view (" + fit.reason + "); unmodelled: " + status_.unmodelled.describe();
      return status_;
    }
    T_table_camera = fit.T_camera_table.inverse();
  }
  if (!have_plane_ || status_.state == TableState::none) set_plane(*T_table_camera);
  if (frames_seen_ > 0 && moved(depth)) {
    if (status_.state == TableState::learning || ++moved_in_row_ >= cfg_.moved_frames) {
      // Learned again, from this frame and a plane fitted to it (the old one moved with the camera).
      const int relearned = status_.relearned + 1;
      reset();
      status_.relearned = relearned;
      const TablePlaneFit fit = fit_table_plane(sample_points(depth, rays_));
      if (fit.ok) T_table_camera = fit.T_camera_table.inverse();
      set_plane(*T_table_camera);
    }
  } else {
    moved_in_row_ = 0;
  }
  if (status_.state != TableState::ready) {
    learn_frame(depth);
    if (frames_seen_ == 1 || frames_seen_ >= cfg_.learn_frames) refine_plane(T_table_camera);
    status_.state = frames_seen_ >= cfg_.learn_frames ? TableState::ready : TableState::learning;
    if (status_.state == TableState::ready) {  // the sums are not needed any more
      sum_ = {}, sum_sq_ = {}, smooth_sum_ = {};
      count_ = {}, smooth_count_ = {};
    }
  } else if (cfg_.plane_refine_every > 0 && ++since_refine_ >= cfg_.plane_refine_every) {
    refine_plane(T_table_camera);
  }
  update_status(&depth);
  if (status_.relearned > 0 && status_.state == TableState::learning)
    status_.message = "the camera moved: the table is learned again (" + std::to_string(status_.relearned) + " times so far)";
  return status_;
}

void TableModel::update_status(const DepthImage* depth) {
  // Once learned, the shares are recounted every 30 frames (a pass over the image and its cells).
  if (depth && status_.state == TableState::ready && status_age_++ % 30 != 0) return;
  const int w = camera_.width, h = camera_.height, c = cfg_.cell_px;
  size_t modelled = 0, learned = 0;
  for (size_t i = 0; i < depth_.size(); ++i) modelled += std::isfinite(depth_[i]), learned += seen_[i];
  const float n = depth_.empty() ? 1.0f : static_cast<float>(depth_.size());
  status_.modelled_share = static_cast<float>(modelled) / n;
  status_.learned_share = static_cast<float>(learned) / n;
  status_.frames = frames_seen_;
  // Unmodelled: the cells with (almost) nothing learned in them.
  ImageRegion r{w, h, 0, 0, 1.0f - status_.learned_share};
  for (int y0 = 0; y0 < h; y0 += c)
    for (int x0 = 0; x0 < w; x0 += c) {
      int pixels = 0, in = 0;
      for (int y = y0; y < std::min(h, y0 + c); ++y)
        for (int x = x0; x < std::min(w, x0 + c); ++x) ++pixels, in += seen_[static_cast<size_t>(y) * w + x];
      if (in * 10 >= pixels) continue;
      r.x0 = std::min(r.x0, x0), r.y0 = std::min(r.y0, y0), r.x1 = std::max(r.x1, std::min(w, x0 + c)), r.y1 = std::max(r.y1, std::min(h, y0 + c));
    }
  if (r.empty()) r = ImageRegion{};
  status_.unmodelled = r;
  status_.ok = status_.state != TableState::none && !heights_.empty() && status_.learned_share >= cfg_.min_modelled_share;
  if (status_.state != TableState::none && !status_.ok)
    status_.message = "no table can be modelled: only " + percent(status_.learned_share) + " of the image lies on a flat table (need " +
                      percent(cfg_.min_modelled_share) + "); unmodelled: " + r.describe();
}

void TableModel::update(const DepthImage& depth, std::span<const std::uint8_t> above) {
  if (status_.state != TableState::ready || heights_.empty() || above.size() < depth.size()) return;
  const int w = depth.width, h = depth.height;
  const float a = cfg_.update_rate, k2 = cfg_.update_sigmas * cfg_.update_sigmas, min_var = cfg_.min_sigma * cfg_.min_sigma;
  const std::uint8_t* K = above.data();
  // A pixel this close (pixels, in its row and column) to a kept one (2: a cluster, track or body)
  // is not updated: an object's lowest sides lie below the height threshold next to it.
  const int kNear = cfg_.learn_clearance_px;
  // The step towards each observation: its window's mean (drift moves the whole table, and the
  // mean of a window's pixels carries a fraction of one pixel's noise) plus the pixel's own
  // difference from that mean, shrunk by the Wiener factor of learning (a fixed bias field is
  // followed per pixel only where learning found one).
  // The window's weights are triangular (a box of a quarter of update_window_px each side, applied
  // twice): the model's error e moves by −rate × its window mean, and a kernel whose Fourier
  // transform is negative somewhere makes that pattern grow at every update instead of
  // shrinking. A flat box's transform (a sinc) is −0.22 between 1.4 and 1.7 cycles per window:
  // with the Wiener factor near 0 (white noise) a row pattern of that period grew by
  // 1 + 0.22 × update_rate an update, to millimetres in a few thousand frames. The triangle's is
  // sinc² ≥ 0 (so is any masked window of it: its weights form a positive semi-definite matrix),
  // and no pattern grows.
  const int quarter = std::max(cfg_.update_window_px / 4, 0);
  std::vector<float> d(static_cast<size_t>(w));
  std::vector<std::uint8_t> ok(static_cast<size_t>(w));
  std::vector<double> sum(static_cast<size_t>(w) + 1), sum2(static_cast<size_t>(w) + 1);
  std::vector<int> cnt(static_cast<size_t>(w) + 1), cnt2(static_cast<size_t>(w) + 1);
  auto box = [&](int x) {  // [lo, hi) of the box around x, clipped to the row
    return std::pair<size_t, size_t>(static_cast<size_t>(std::max(x - quarter, 0)), static_cast<size_t>(std::min(x + quarter + 1, w)));
  };
  for (int y = update_phase_ % cfg_.update_row_stride; y < h; y += cfg_.update_row_stride) {
    const size_t row = static_cast<size_t>(y) * w;
    for (int x = 0; x < w; ++x) {
      const size_t i = row + static_cast<size_t>(x);
      const float z = depth.data[i];
      ok[static_cast<size_t>(x)] = 0;
      if (K[i] || !valid_depth(z) || !std::isfinite(depth_[i])) continue;
      if ((x >= kNear && K[i - kNear] == 2) || (x >= kNear / 2 && K[i - kNear / 2] == 2) || (x + kNear < w && K[i + kNear] == 2) ||
          (x + kNear / 2 < w && K[i + kNear / 2] == 2) || (y >= kNear && K[i - kNear * static_cast<size_t>(w)] == 2) ||
          (y >= kNear / 2 && K[i - kNear / 2 * static_cast<size_t>(w)] == 2) || (y + kNear < h && K[i + kNear * static_cast<size_t>(w)] == 2) ||
          (y + kNear / 2 < h && K[i + kNear / 2 * static_cast<size_t>(w)] == 2))
        continue;
      d[static_cast<size_t>(x)] = z - depth_[i];
      ok[static_cast<size_t>(x)] = d[static_cast<size_t>(x)] * d[static_cast<size_t>(x)] <= k2 * var_[i];
    }
    for (int x = 0; x < w; ++x) {
      sum[static_cast<size_t>(x) + 1] = sum[static_cast<size_t>(x)] + (ok[static_cast<size_t>(x)] ? d[static_cast<size_t>(x)] : 0.0f);
      cnt[static_cast<size_t>(x) + 1] = cnt[static_cast<size_t>(x)] + ok[static_cast<size_t>(x)];
    }
    // The boxes' sums, summed again over a box: the triangle-weighted sums of d and of ok.
    for (int x = 0; x < w; ++x) {
      const auto [lo, hi] = box(x);
      sum2[static_cast<size_t>(x) + 1] = sum2[static_cast<size_t>(x)] + (sum[hi] - sum[lo]);
      cnt2[static_cast<size_t>(x) + 1] = cnt2[static_cast<size_t>(x)] + (cnt[hi] - cnt[lo]);
    }
    for (int x = 0; x < w; ++x) {
      if (!ok[static_cast<size_t>(x)]) continue;
      const size_t i = row + static_cast<size_t>(x);
      const auto [lo, hi] = box(x);  // x itself is ok: the weights' sum is at least 1
      const float mean = static_cast<float>((sum2[hi] - sum2[lo]) / (cnt2[hi] - cnt2[lo]));
      const float own = d[static_cast<size_t>(x)];
      const float wiener = bias_var_ / (bias_var_ + var_[i]);
      depth_[i] += a * (mean + wiener * (own - mean));
      var_[i] = std::max(min_var, (1 - a) * (var_[i] + a * (own - mean) * (own - mean)));
      seen_[i] = 1;
      heights_[i] = depth_[i] * up_dot_[i] + up0_;
    }
  }
  ++update_phase_;
}

void TableModel::learn(const std::vector<DepthImage>& frames, std::optional<Pose>& T_table_camera) {
  for (const DepthImage& f : frames) observe(f, T_table_camera);
}

// File: the magic, u32 width and height, f64 fx fy cx cy, u32 frames learned, then per pixel f32
// depth (NaN none), f32 σ, u8 seen. Native (little-endian) byte order.
void TableModel::save(const std::string& path) const {
  std::ofstream f(path, std::ios::binary);
  if (!f) throw InputError(path, "cannot write the table model");
  auto put = [&f](const auto& v) { f.write(reinterpret_cast<const char*>(&v), sizeof v); };
  f.write(kMagic, sizeof kMagic);
  put(static_cast<std::uint32_t>(camera_.width)), put(static_cast<std::uint32_t>(camera_.height));
  put(camera_.fx), put(camera_.fy), put(camera_.cx), put(camera_.cy);
  put(static_cast<std::uint32_t>(frames_seen_));
  f.write(reinterpret_cast<const char*>(depth_.data()), static_cast<std::streamsize>(depth_.size() * sizeof(float)));
  std::vector<float> sig(var_.size());
  for (size_t i = 0; i < var_.size(); ++i) sig[i] = std::sqrt(var_[i]);
  f.write(reinterpret_cast<const char*>(sig.data()), static_cast<std::streamsize>(sig.size() * sizeof(float)));
  f.write(reinterpret_cast<const char*>(seen_.data()), static_cast<std::streamsize>(seen_.size()));
  if (!f) throw InputError(path, "writing the table model failed");
}

TableModel TableModel::load(const std::string& path, const CameraModel& camera, TableModelConfig cfg) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path, "cannot open the table model");
  const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  constexpr size_t kHeader = sizeof kMagic + 2 * 4 + 4 * 8 + 4;
  if (bytes.size() < sizeof kMagic || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw InputError(path, "not a table model file (no FPTABLE1 header)");
  if (bytes.size() < kHeader)
    throw InputError(path, "truncated: " + std::to_string(bytes.size()) + " bytes, the header alone is " + std::to_string(kHeader));
  size_t at = sizeof kMagic;
  auto get = [&](auto& v) { std::memcpy(&v, bytes.data() + at, sizeof v), at += sizeof v; };
  std::uint32_t w = 0, h = 0, frames = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  get(w), get(h), get(fx), get(fy), get(cx), get(cy), get(frames);
  if (static_cast<int>(w) != camera.width || static_cast<int>(h) != camera.height) {
    std::ostringstream s;
    s << "made for a " << w << "×" << h << " camera, this camera is " << camera.width << "×" << camera.height;
    throw InputError(path, s.str());
  }
  auto differs = [](double a, double b) { return std::abs(a - b) > 1e-3 * std::max(1.0, std::abs(b)); };
  if (differs(fx, camera.fx) || differs(fy, camera.fy) || differs(cx, camera.cx) || differs(cy, camera.cy)) {
    std::ostringstream s;
    s << "made for another camera: fx fy cx cy " << fx << " " << fy << " " << cx << " " << cy << ", this camera's are " << camera.fx << " "
      << camera.fy << " " << camera.cx << " " << camera.cy;
    throw InputError(path, s.str());
  }
  const size_t n = static_cast<size_t>(w) * h, expected = kHeader + n * (2 * sizeof(float) + 1);
  if (bytes.size() != expected)
    throw InputError(path, (bytes.size() < expected ? "truncated: " : "trailing bytes: ") + std::to_string(bytes.size()) + " bytes, a " +
                               std::to_string(w) + "×" + std::to_string(h) + " model has " + std::to_string(expected));
  TableModel m(camera, cfg);
  std::memcpy(m.depth_.data(), bytes.data() + at, n * sizeof(float));
  at += n * sizeof(float);
  std::vector<float> sig(n);
  std::memcpy(sig.data(), bytes.data() + at, n * sizeof(float));
  at += n * sizeof(float);
  std::memcpy(m.seen_.data(), bytes.data() + at, n);
  for (size_t i = 0; i < n; ++i) {
    const bool none = std::isnan(m.depth_[i]);
    if ((!none && !valid_depth(m.depth_[i])) || !(sig[i] >= 0 && std::isfinite(sig[i])) || m.seen_[i] > 1 || (none && m.seen_[i])) {
      std::ostringstream s;
      s << "pixel (" << i % w << ", " << i / w << ") holds depth " << m.depth_[i] << " m, sigma " << sig[i] << " m, seen " << int{m.seen_[i]}
        << ": not a table depth";
      throw InputError(path, s.str());
    }
    m.var_[i] = std::max(cfg.min_sigma * cfg.min_sigma, sig[i] * sig[i]);
  }
  m.frames_seen_ = static_cast<int>(std::max<std::uint32_t>(frames, static_cast<std::uint32_t>(m.cfg_.learn_frames)));
  m.status_.state = TableState::ready;
  m.sum_ = {}, m.sum_sq_ = {}, m.smooth_sum_ = {};
  m.count_ = {}, m.smooth_count_ = {};
  m.update_status(nullptr);
  return m;
}

}  // namespace flowput::perception
