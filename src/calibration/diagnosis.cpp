#include "calibration/diagnosis.hpp"

#include <algorithm>
#include <cstdio>

#include "core/point_set.hpp"
#include "perception/table_plane.hpp"

namespace flowput::calibration {

namespace {
std::string fmt(const char* f, double a, double b = 0, double c = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c);
  return buf;
}
}  // namespace

PatternStats pattern_stats(const DecodedImage& d, const DepthImage& depth, const std::string& view) {
  PatternStats s;
  s.view = view;
  for (float z : depth.data) s.valid_pixels += z > 0;
  s.lit_share = s.valid_pixels ? static_cast<float>(d.lit_pixels) / s.valid_pixels : 0.0f;
  s.decoded_share = d.lit_pixels ? static_cast<float>(d.decoded_pixels) / d.lit_pixels : 0.0f;
  s.saturated_share = d.lit_pixels ? static_cast<float>(d.saturated_pixels) / d.lit_pixels : 0.0f;
  s.median_contrast = d.median_contrast;
  s.median_black = d.median_black;
  return s;
}

std::vector<Diagnosis> diagnose_patterns(const PatternStats& s, const DiagnosisConfig& cfg) {
  std::vector<Diagnosis> out;
  const std::string in = s.view.empty() ? "" : " (" + s.view + ")";
  const bool washed = s.saturated_share > cfg.max_saturated_share ||
                     (s.median_black > cfg.max_black_level && s.median_contrast < cfg.min_contrast);
  if (washed) {
    out.push_back({"PATTERNS_WASHED_OUT",
                   fmt("%.0f %% of the lit pixels saturate under white, the black level is %.0f grey levels, contrast %.0f", 100 * s.saturated_share,
                       s.median_black, s.median_contrast) + in,
                   "shorten the camera's exposure or lower its gain, dim the room light, turn the projector's brightness "
                   "or the camera's gamma down until white stays below saturation",
                   s.decoded_share < cfg.min_decoded_share});
  } else if (s.lit_share < cfg.min_lit_share || s.median_contrast < cfg.min_contrast || s.decoded_share < cfg.min_decoded_share) {
    out.push_back({"PATTERNS_TOO_DARK",
                   fmt("white − black contrast is %.0f grey levels (need %.0f); %.0f %% of the lit pixels decode", s.median_contrast,
                       cfg.min_contrast, 100 * s.decoded_share) +
                       fmt(", %.1f %% of the camera's pixels are lit", 100 * s.lit_share) + in,
                   "make sure the projector shows the patterns full-screen, then lengthen the camera's exposure or raise its "
                   "gain, raise the projector's brightness, dim the room light; a dark table surface needs more light (or "
                   "a sheet of white paper)",
                   s.lit_share < cfg.min_lit_share || s.decoded_share < 0.2f});
  }
  return out;
}

float off_plane_share(const std::vector<Correspondence>& points, const DiagnosisConfig& cfg) {
  if (points.size() < 10) return 0;
  PointSet ps;
  for (const auto& c : points) ps.points.push_back(c.p_camera.cast<float>());
  perception::TablePlaneConfig pc;
  pc.min_inlier_share = 0.05f;
  const perception::TablePlaneFit fit = perception::fit_table_plane(ps, pc);
  if (!fit.ok) return 1;  // no dominant plane at all
  size_t off = 0;
  for (const auto& p : ps.points) off += std::abs(fit.plane_camera.signed_distance(p)) > cfg.off_plane_m;
  return static_cast<float>(off) / ps.points.size();
}

std::vector<Diagnosis> diagnose_geometry(float off_plane, double relative_fx_sigma, const DiagnosisConfig& cfg) {
  std::vector<Diagnosis> out;
  const bool flat = off_plane < cfg.min_off_plane_share;
  const bool weak = relative_fx_sigma > cfg.max_relative_fx_sigma;
  if (flat || weak)
    out.push_back({"SCENE_TOO_FLAT",
                   flat ? fmt("only %.1f %% of the decoded points are more than %.0f mm off the table plane (need %.0f %%)",
                              100 * off_plane, 1000 * cfg.off_plane_m, 100 * cfg.min_off_plane_share)
                        : fmt("the focal length is uncertain by %.2f %% (limit %.2f %%)", 100 * relative_fx_sigma,
                              100 * cfg.max_relative_fx_sigma),
                   "put boxes of different heights (10-30 cm) or a tilted board on the table, spread over the projected "
                   "area, and calibrate again; more views (move them between views) help",
                   flat});
  return out;
}

float projector_coverage(const std::vector<Eigen::Vector2d>& px, int width, int height, int cell) {
  const int cw = (width + cell - 1) / cell, ch = (height + cell - 1) / cell;
  std::vector<char> hit(static_cast<size_t>(cw) * ch, 0);
  for (const auto& p : px) {
    const int x = static_cast<int>(p.x() + 0.5) / cell, y = static_cast<int>(p.y() + 0.5) / cell;
    if (x >= 0 && y >= 0 && x < cw && y < ch) hit[static_cast<size_t>(y) * cw + x] = 1;
  }
  return static_cast<float>(std::count(hit.begin(), hit.end(), 1)) / hit.size();
}

std::vector<Diagnosis> diagnose_coverage(float coverage, const DiagnosisConfig& cfg) {
  if (coverage >= cfg.min_coverage) return {};
  return {{"LOW_COVERAGE",
           fmt("the camera decodes only %.0f %% of the projector's image (need %.0f %%)", 100 * coverage, 100 * cfg.min_coverage),
           "aim the projector at the table inside the camera's view (or move the camera), clear shadows and dark areas "
           "from the projected area; the residual picture shows which parts are missing",
           false}};
}

bool has(const std::vector<Diagnosis>& list, const std::string& name) {
  return std::any_of(list.begin(), list.end(), [&](const Diagnosis& d) { return d.name == name; });
}

}  // namespace flowput::calibration
