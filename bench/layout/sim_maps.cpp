#include "sim_maps.hpp"

#include <opencv2/imgproc.hpp>

#include <cmath>

#include "core/depth_cloud.hpp"

namespace flowput::bench {

cv::Mat1f height_map(const BopFrame& f, const Pose& T_table_camera, const surface::TableGrid& g, cv::Mat1w* instances) {
  cv::Mat1f h(g.rows, g.cols, std::numeric_limits<float>::quiet_NaN());
  if (instances) *instances = cv::Mat1w(g.rows, g.cols, std::uint16_t{0});
  const PointSet pts = depth_to_points(f.depth, f.camera);
  for (size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3f& pc = pts.points[i];
    if (!std::isfinite(pc.z())) continue;
    const Eigen::Vector3f p = T_table_camera * pc;
    const Eigen::Vector2f c = g.to_cell(p.head<2>());
    const int col = static_cast<int>(c.x()), row = static_cast<int>(c.y());
    if (col < 0 || row < 0 || col >= g.cols || row >= g.rows) continue;
    float& v = h(row, col);
    if (std::isnan(v) || p.z() > v) {
      v = p.z();
      if (instances && !f.instances.empty()) (*instances)(row, col) = f.instances.data[i];
    }
  }
  // Cells between depth pixels (2 mm cells, ≈ 2.5 mm pixels): take the highest neighbour.
  cv::Mat1f filled = h.clone();
  for (int pass = 0; pass < 2; ++pass) {
    cv::Mat1f src = filled.clone();
    for (int r = 0; r < g.rows; ++r)
      for (int c = 0; c < g.cols; ++c) {
        if (!std::isnan(src(r, c))) continue;
        float best = std::numeric_limits<float>::quiet_NaN();
        std::uint16_t id = 0;
        for (int dr = -1; dr <= 1; ++dr)
          for (int dc = -1; dc <= 1; ++dc) {
            const int rr = r + dr, cc = c + dc;
            if (rr < 0 || cc < 0 || rr >= g.rows || cc >= g.cols || std::isnan(src(rr, cc))) continue;
            if (std::isnan(best) || src(rr, cc) > best) {
              best = src(rr, cc);
              if (instances) id = (*instances)(rr, cc);
            }
          }
        filled(r, c) = best;
        if (instances && !std::isnan(best)) (*instances)(r, c) = id;
      }
  }
  return filled;
}

SimTable build_sim_table(const sim::Simulator& clean, const surface::TableGrid& g) {
  SimTable t;
  t.grid = g;
  const BopFrame f = clean.frame(0);
  cv::Mat1w inst;
  const cv::Mat1f h = height_map(f, clean.T_table_camera(), g, &inst);
  // Albedo per cell → grey.
  const sim::SurfaceTexture& tex = clean.table_texture();
  cv::Mat1b gray(g.rows, g.cols);
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c) {
      const Eigen::Vector2f p = g.centre(c, r);
      const Rgb8 a = tex.sample(p.x(), p.y());
      gray(r, c) = static_cast<std::uint8_t>(0.299f * a.r + 0.587f * a.g + 0.114f * a.b);
    }
  cv::Mat1f gx, gy, mag;
  cv::Sobel(gray, gx, CV_32F, 1, 0);
  cv::Sobel(gray, gy, CV_32F, 0, 1);
  cv::magnitude(gx, gy, mag);
  t.P_static = cv::Mat1b(g.rows, g.cols);
  t.obstacles = cv::Mat1b(g.rows, g.cols, std::uint8_t{0});
  t.clutter = cv::Mat1b(g.rows, g.cols, std::uint8_t{0});
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c) {
      // C: Sobel magnitude / 2; L: darkness below grey 110, inverted and scaled to 255.
      const float C = mag(r, c) / 2.0f;
      const float L = gray(r, c) < 110 ? (110.0f - gray(r, c)) / 110.0f * 255.0f : 0.0f;
      float P = std::min(255.0f, C + L);
      const std::uint16_t id = inst(r, c);
      const float z = h(r, c);
      if (std::isnan(z)) P = 255;  // the camera does not see it
      const bool raised = !std::isnan(z) && z > 0.004f;
      if (raised && id >= sim::kInstanceObject && id < sim::kInstanceClutter) t.obstacles(r, c) = 255;
      if (raised && id >= sim::kInstanceClutter && id < sim::kInstanceHand) {
        t.clutter(r, c) = 255;
        P = 255;
      }
      t.P_static(r, c) = static_cast<std::uint8_t>(P);
    }
  // Tangible footprints: close the holes of the top-down splat, grow by 2 cells (4 mm).
  cv::morphologyEx(t.obstacles, t.obstacles, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_ELLIPSE, {5, 5}));
  cv::dilate(t.obstacles, t.obstacles, cv::getStructuringElement(cv::MORPH_ELLIPSE, {5, 5}));
  cv::morphologyEx(t.clutter, t.clutter, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_ELLIPSE, {5, 5}));
  // Printed matter and notebooks (the texture's items), rasterised from their specs.
  for (const auto& it : clean.scenario().table.texture.items) {
    const float ca = std::cos(it.angle), sa = std::sin(it.angle);
    std::vector<cv::Point> poly;
    for (auto [sx, sy] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}) {
      const Eigen::Vector2f d(0.5f * sx * it.size.x(), 0.5f * sy * it.size.y());
      const Eigen::Vector2f p = it.centre + Eigen::Vector2f(ca * d.x() - sa * d.y(), sa * d.x() + ca * d.y());
      const Eigen::Vector2f q = g.to_cell(p);
      poly.emplace_back(static_cast<int>(std::lround(q.x())), static_cast<int>(std::lround(q.y())));
    }
    cv::fillConvexPoly(t.clutter, poly, 255);
  }
  for (size_t k = 0; k < clean.scenario().objects.size(); ++k) {
    const auto& o = clean.scenario().objects[k];
    t.object_xy.push_back(o.pose.head<2>());
  }
  return t;
}

cv::Mat1b frame_map(const SimTable& t, const cv::Mat1f& height) {
  cv::Mat1f hmm = height * 1000.0f;  // millimetres
  cv::patchNaNs(hmm, 0);
  cv::Mat1f gx, gy, mag;
  cv::Sobel(hmm, gx, CV_32F, 1, 0);
  cv::Sobel(hmm, gy, CV_32F, 0, 1);
  cv::magnitude(gx, gy, mag);
  cv::Mat1b P(t.grid.rows, t.grid.cols);
  for (int r = 0; r < P.rows; ++r)
    for (int c = 0; c < P.cols; ++c) P(r, c) = static_cast<std::uint8_t>(std::min(255.0f, t.P_static(r, c) + 3.0f * mag(r, c)));
  return P;
}

}  // namespace flowput::bench
