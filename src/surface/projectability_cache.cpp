#include "surface/projectability_cache.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <string>

#include "core/error.hpp"

namespace flowput::surface {

void ProjectabilityCache::reset() {
  merged_ = {};
  clean_color_.release();
  clean_ir_.release();
  clean_.release();
  stale_.release();
  map_ = {};
  stats_ = {};
}

const ProjectabilityMap& ProjectabilityCache::update(const TableMap& fresh, const cv::Mat1b& projected_in, const cv::Mat1b& user_mask) {
  check_table_map(fresh, "ProjectabilityCache::update");
  const int cols = fresh.grid.cols, rows = fresh.grid.rows;
  if (!projected_in.empty() && (projected_in.cols != cols || projected_in.rows != rows))
    throw InputError("ProjectabilityCache::update", "projected mask is " + std::to_string(projected_in.cols) + "x" +
                                                        std::to_string(projected_in.rows) + ", the grid " + std::to_string(cols) +
                                                        "x" + std::to_string(rows));
  const TableGrid& g = fresh.grid;
  if (empty() || merged_.grid.cols != cols || merged_.grid.rows != rows || merged_.grid.cell != g.cell ||
      merged_.grid.x_min != g.x_min || merged_.grid.y_min != g.y_min) {
    reset();
    merged_.grid = g;
    clean_color_ = cv::Mat3b::zeros(rows, cols);
    clean_ir_ = cv::Mat1f(rows, cols, 0.0f);
    clean_ = cv::Mat1b::zeros(rows, cols);
    stale_ = cv::Mat1b::zeros(rows, cols);
  }
  cv::Mat1b projected;
  if (projected_in.empty()) {
    projected = cv::Mat1b::zeros(rows, cols);
  } else {
    const int m = static_cast<int>(std::lround(cfg_.projected_margin / g.cell));
    if (m > 0)
      cv::dilate(projected_in, projected, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * m + 1, 2 * m + 1)));
    else
      projected = projected_in.clone();
  }
  // Depth, IR and visibility are always fresh.
  fresh.height.copyTo(merged_.height);
  fresh.ir.copyTo(merged_.ir);
  fresh.seen.copyTo(merged_.seen);
  merged_.color.create(rows, cols);
  stats_ = {};

  // Changed IR under projection.
  changed_.create(rows, cols);
  const float ratio = cfg_.ir_change_ratio;
  for (int r = 0; r < rows; ++r) {
    const std::uint8_t *P = projected.ptr<std::uint8_t>(r), *K = clean_.ptr<std::uint8_t>(r), *S = fresh.seen.ptr<std::uint8_t>(r);
    const float *I = fresh.ir.ptr<float>(r), *R = clean_ir_.ptr<float>(r);
    std::uint8_t* C = changed_.ptr<std::uint8_t>(r);
    for (int c = 0; c < cols; ++c) {
      C[c] = 0;
      if (!P[c] || !K[c] || !S[c]) continue;
      const float ir = I[c], ref = R[c];
      if (!(ir == ir) || !(ref > 0)) continue;  // no IR: nothing to watch
      if (std::abs(ir / ref - 1.0f) > ratio) {
        C[c] = 255;
        ++stats_.changed;
      }
    }
  }
  // Blocks with enough changed cells turn stale (their projected cells).
  const int b = std::max(1, static_cast<int>(std::lround(cfg_.block / g.cell)));
  for (int r0 = 0; r0 < rows; r0 += b)
    for (int c0 = 0; c0 < cols; c0 += b) {
      const cv::Rect box(c0, r0, std::min(b, cols - c0), std::min(b, rows - r0));
      const int n_changed = cv::countNonZero(changed_(box));
      if (n_changed == 0) continue;
      const int n_seen = std::max(1, cv::countNonZero(fresh.seen(box)));
      if (n_changed < cfg_.block_share * static_cast<float>(n_seen)) continue;
      for (int r = box.y; r < box.y + box.height; ++r)
        for (int c = box.x; c < box.x + box.width; ++c)
          if (projected(r, c) && !stale_(r, c)) {
            stale_(r, c) = 255;
            ++stats_.newly_stale;
          }
    }

  // Merge.
  for (int r = 0; r < rows; ++r) {
    const std::uint8_t* P = projected.ptr<std::uint8_t>(r);
    std::uint8_t *K = clean_.ptr<std::uint8_t>(r), *T = stale_.ptr<std::uint8_t>(r);
    const std::uint8_t* S = fresh.seen.ptr<std::uint8_t>(r);
    const cv::Vec3b* F = fresh.color.ptr<cv::Vec3b>(r);
    const float* I = fresh.ir.ptr<float>(r);
    cv::Vec3b *CC = clean_color_.ptr<cv::Vec3b>(r), *M = merged_.color.ptr<cv::Vec3b>(r);
    float* CI = clean_ir_.ptr<float>(r);
    for (int c = 0; c < cols; ++c) {
      if (!P[c]) {
        // A clean look: refresh (a cell the camera does not see now keeps no reference).
        M[c] = F[c];
        CC[c] = F[c];
        CI[c] = I[c];
        K[c] = S[c] ? 255 : 0;
        T[c] = 0;
        ++stats_.refreshed;
      } else if (!K[c]) {
        M[c] = F[c];  // never seen clean: the best there is, and stale
        if (!T[c]) T[c] = 255, ++stats_.newly_stale;
      } else if (T[c]) {
        const float ref = CI[c], ir = I[c];
        const float k = ref > 0 && ir == ir ? std::clamp(ir / ref, 0.0f, 4.0f) : 1.0f;
        for (int ch = 0; ch < 3; ++ch) M[c][ch] = static_cast<std::uint8_t>(std::clamp(CC[c][ch] * k + 0.5f, 0.0f, 255.0f));
      } else {
        M[c] = CC[c];
        ++stats_.kept;
      }
      if (T[c]) ++stats_.stale;
    }
  }
  map_ = compute_projectability(merged_, user_mask, cfg_.projectability);
  return map_;
}

cv::Mat1b projector_footprint(const TableGrid& grid, const CameraModel& projector, const Pose& T_table_projector,
                              const ColorImage& image, int threshold, const cv::Mat1f& height) {
  cv::Mat1b out = cv::Mat1b::zeros(grid.rows, grid.cols);
  if (image.empty()) return out;
  if (image.width != projector.width || image.height != projector.height)
    throw InputError("projector_footprint", "image is " + std::to_string(image.width) + "x" + std::to_string(image.height) +
                                                ", the projector " + std::to_string(projector.width) + "x" + std::to_string(projector.height));
  const Pose T_projector_table = T_table_projector.inverse();
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.cols; ++c) {
      const Eigen::Vector2f xy = grid.centre(c, r);
      float h = height.empty() ? 0.0f : height(r, c);
      if (!(h == h)) h = 0;
      const auto uv = projector.project((T_projector_table * Eigen::Vector3f(xy.x(), xy.y(), h)).cast<double>());
      if (!uv) continue;
      const int u = static_cast<int>(std::lround(uv->x())), v = static_cast<int>(std::lround(uv->y()));
      if (u < 0 || v < 0 || u >= image.width || v >= image.height) continue;
      const Rgb8 p = image.at(u, v);
      if (std::max({p.r, p.g, p.b}) > threshold) out(r, c) = 255;
    }
  return out;
}

}  // namespace flowput::surface
