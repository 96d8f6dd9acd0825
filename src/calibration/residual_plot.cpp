#include "calibration/residual_plot.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.hpp"

namespace flowput::calibration {

void write_residual_plot(const std::filesystem::path& file, const CalibrationResult& r, const ResidualPlotConfig& cfg) {
  const int pw = r.calibration.projector.width > 0 ? r.calibration.projector.width : 1280;
  const int ph = r.calibration.projector.height > 0 ? r.calibration.projector.height : 800;
  const int cw = (pw + cfg.cell_px - 1) / cfg.cell_px, ch = (ph + cfg.cell_px - 1) / cfg.cell_px;
  struct Cell {
    std::vector<double> err;
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  };
  std::vector<Cell> cells(static_cast<size_t>(cw) * ch);
  const Pose T_cp = r.calibration.T_camera_projector();
  for (size_t i = 0; i < r.correspondences.size(); ++i) {
    if (!r.ok || i >= r.solution.inlier.size() || !r.solution.inlier[i]) continue;
    const auto& c = r.correspondences[i];
    const auto uv = project_to_projector(r.calibration.projector, T_cp, c.p_camera);
    if (!uv) continue;
    const int x = std::clamp(static_cast<int>(c.projector_px.x() + 0.5) / cfg.cell_px, 0, cw - 1);
    const int y = std::clamp(static_cast<int>(c.projector_px.y() + 0.5) / cfg.cell_px, 0, ch - 1);
    Cell& cell = cells[static_cast<size_t>(y) * cw + x];
    cell.err.push_back((*uv - c.projector_px).norm());
    cell.sum += *uv - c.projector_px;
  }
  const double s = static_cast<double>(cfg.image_width) / pw;  // picture px per projector px
  const int W = cfg.image_width, H = static_cast<int>(std::lround(ph * s)), legend = 70;
  cv::Mat img(H + legend, W, CV_8UC3, cv::Scalar(40, 40, 40));
  cv::Mat lut(1, 256, CV_8UC1);
  for (int k = 0; k < 256; ++k) lut.at<std::uint8_t>(k) = static_cast<std::uint8_t>(k);
  cv::Mat colours;
  cv::applyColorMap(lut, colours, cv::COLORMAP_JET);
  for (int y = 0; y < ch; ++y)
    for (int x = 0; x < cw; ++x) {
      Cell& cell = cells[static_cast<size_t>(y) * cw + x];
      const cv::Rect rc(static_cast<int>(x * cfg.cell_px * s), static_cast<int>(y * cfg.cell_px * s),
                        static_cast<int>(std::ceil(cfg.cell_px * s)), static_cast<int>(std::ceil(cfg.cell_px * s)));
      if (cell.err.empty()) {
        cv::rectangle(img, rc, cv::Scalar(90, 90, 90), cv::FILLED);
        continue;
      }
      std::nth_element(cell.err.begin(), cell.err.begin() + cell.err.size() / 2, cell.err.end());
      const double m = cell.err[cell.err.size() / 2];
      const int k = std::clamp(static_cast<int>(255 * m / cfg.full_scale_px), 0, 255);
      cv::rectangle(img, rc, cv::Scalar(colours.at<cv::Vec3b>(k)), cv::FILLED);
      const Eigen::Vector2d mean = cell.sum / static_cast<double>(cell.err.size());
      const cv::Point2d c0(rc.x + rc.width / 2.0, rc.y + rc.height / 2.0);
      const cv::Point2d c1 = c0 + cv::Point2d(mean.x(), mean.y()) * cfg.arrow_gain * s;
      cv::arrowedLine(img, c0, c1, cv::Scalar(255, 255, 255), 1, cv::LINE_AA, 0, 0.3);
    }
  // Legend: the colour bar and the numbers.
  for (int x = 0; x < 256; ++x)
    cv::line(img, {10 + x, H + 10}, {10 + x, H + 25}, cv::Scalar(colours.at<cv::Vec3b>(x)));
  char buf[256];
  std::snprintf(buf, sizeof buf, "0 .. %.1f px median error per %d px cell; arrows x%.0f; grey: no points", cfg.full_scale_px,
                cfg.cell_px, cfg.arrow_gain);
  cv::putText(img, buf, {280, H + 23}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(230, 230, 230), 1, cv::LINE_AA);
  std::snprintf(buf, sizeof buf, "reprojection median %.3f px, p95 %.3f px, coverage %.0f %%, %d points", r.median_px, r.p95_px,
                100 * r.coverage, r.solution.inliers);
  cv::putText(img, buf, {10, H + 52}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(230, 230, 230), 1, cv::LINE_AA);
  if (!cv::imwrite(file.string(), img)) throw InputError(file.string(), "cannot write the residual picture");
}

}  // namespace flowput::calibration
