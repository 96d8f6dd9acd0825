// Simulated depth noise against real sensors, for docs/BENCHMARKS.md.
//
//   noise_compare_bench OUT_DIR [DATA_DIR]
//
// Real: a plane fitted (RANSAC, then least squares on the inliers) to the labelled table points
// of the seven mosd/ Kinect v1 scenes, residual σ/RMS/p99; per-pixel temporal std over the three
// pcl_grabber_seq/ depth TIFFs as a function of depth.
// Simulated: the same geometry rendered analytically (ray–plane per pixel, the real camera's
// intrinsics), noise applied (kinect_v1_like() against the v1 data; the default Kinect v2 model
// beside it; the real_desk preset with the desk errors of sim/desk_errors.hpp), the same
// statistics, and the block statistics of the residual image (σ of 16 × 16-pixel block means,
// span of 64 × 64-pixel block means) with a pass/fail against the real scenes. Then the default v2 model on a bare table at 0.95 m and a
// surface at 1 m through the two real Kinect v2 calibrations, against the paper's ±1 cm (§4.1.2)
// and ±5 mm (§9.1), and the time apply_depth_noise takes for a 512×424 frame.
//
// Writes OUT_DIR/noise_compare.md and OUT_DIR/noise_hist.png.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/camera_model.hpp"
#include "core/depth_cloud.hpp"
#include "core/plane.hpp"
#include "io/pcd_io.hpp"
#include "sim/depth_noise.hpp"
#include "sim/desk_errors.hpp"
#include "sim/random.hpp"

namespace fs = std::filesystem;
using namespace flowput;

namespace {

// ---------------------------------------------------------------- statistics

struct ResidualStats {
  size_t n = 0;
  double mean_mm = 0, sigma_mm = 0, rms_mm = 0, p99_mm = 0, max_mm = 0;  // p99, max of |r|
};

ResidualStats stats_of(const std::vector<double>& r_m) {
  ResidualStats s;
  s.n = r_m.size();
  if (r_m.empty()) return s;
  double sum = 0, sum2 = 0;
  std::vector<double> a(r_m.size());
  for (size_t i = 0; i < r_m.size(); ++i) {
    sum += r_m[i];
    sum2 += r_m[i] * r_m[i];
    a[i] = std::abs(r_m[i]);
  }
  const double n = static_cast<double>(r_m.size());
  s.mean_mm = 1e3 * sum / n;
  s.rms_mm = 1e3 * std::sqrt(sum2 / n);
  s.sigma_mm = std::sqrt(std::max(0.0, s.rms_mm * s.rms_mm - s.mean_mm * s.mean_mm));
  const size_t k = std::min(a.size() - 1, static_cast<size_t>(0.99 * n));
  std::nth_element(a.begin(), a.begin() + static_cast<long>(k), a.end());
  s.p99_mm = 1e3 * a[k];
  s.max_mm = 1e3 * *std::max_element(a.begin(), a.end());
  return s;
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  const size_t k = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

// ---------------------------------------------------------------- plane fit (measurement only)

// Least-squares plane (orthogonal distances) through points: centroid and the smallest
// eigenvector of the scatter matrix.
Plane least_squares_plane(const std::vector<Eigen::Vector3f>& pts) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : pts) c += p.cast<double>();
  c /= static_cast<double>(pts.size());
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) {
    const Eigen::Vector3d q = p.cast<double>() - c;
    S += q * q.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S);
  Eigen::Vector3d n = es.eigenvectors().col(0);
  if (n.z() > 0) n = -n;  // face the camera
  return Plane::from_point_normal(c.cast<float>(), n.cast<float>());
}

// RANSAC (3-point hypotheses, inlier band `threshold_m`), then least squares on the inliers of
// the best hypothesis, then once more on the inliers of the refined plane.
Plane fit_table_plane(const std::vector<Eigen::Vector3f>& pts, float threshold_m, std::uint32_t seed) {
  std::mt19937 rng(seed);  // mt19937's raw output is specified by the standard
  size_t best_count = 0;
  Plane best;
  for (int it = 0; it < 300; ++it) {
    const auto& a = pts[rng() % pts.size()];
    const auto& b = pts[rng() % pts.size()];
    const auto& c = pts[rng() % pts.size()];
    const Eigen::Vector3f n = (b - a).cross(c - a);
    if (n.norm() < 1e-9f) continue;
    const Plane h = Plane::from_point_normal(a, n);
    size_t count = 0;
    for (size_t i = 0; i < pts.size(); i += 7) count += std::abs(h.signed_distance(pts[i])) < threshold_m;
    if (count > best_count) best_count = count, best = h;
  }
  Plane plane = best;
  for (int refine = 0; refine < 2; ++refine) {
    std::vector<Eigen::Vector3f> inliers;
    for (const auto& p : pts)
      if (std::abs(plane.signed_distance(p)) < threshold_m) inliers.push_back(p);
    plane = least_squares_plane(inliers);
  }
  return plane;
}

std::vector<double> residuals(const std::vector<Eigen::Vector3f>& pts, const Plane& plane) {
  std::vector<double> r;
  r.reserve(pts.size());
  for (const auto& p : pts) r.push_back(plane.signed_distance(p));
  return r;
}

// ---------------------------------------------------------------- rendering

// Clean depth of `plane` seen by `camera` at the pixels where mask != 0 (all when mask empty),
// and |cos| of the incidence angle there. Ray–plane per pixel, through the camera's distortion.
void render_plane(const CameraModel& camera, const Plane& plane, const std::vector<std::uint8_t>& mask,
                  DepthImage& depth, Image<float>& cos_incidence) {
  const auto rays = pixel_rays(camera);
  depth = DepthImage(camera.width, camera.height, 0.0f);
  cos_incidence = Image<float>(camera.width, camera.height, 0.0f);
  for (size_t i = 0; i < rays.size(); ++i) {
    if (!mask.empty() && !mask[i]) continue;
    const float nr = plane.normal.dot(rays[i]);
    if (std::abs(nr) < 1e-9f) continue;
    const float z = -plane.d / nr;  // the point is z · ray, ray.z = 1
    if (z <= 0) continue;
    depth.data[i] = z;
    cos_incidence.data[i] = std::abs(nr) / rays[i].norm();
  }
}

std::vector<Eigen::Vector3f> valid_points(const DepthImage& depth, const std::vector<Eigen::Vector3f>& rays) {
  std::vector<Eigen::Vector3f> pts;
  for (size_t i = 0; i < depth.data.size(); ++i)
    if (depth.data[i] > 0) pts.push_back(rays[i] * depth.data[i]);
  return pts;
}

CameraModel pinhole(int w, int h, double fx, double fy, double cx, double cy) {
  CameraModel c;
  c.width = w, c.height = h, c.fx = fx, c.fy = fy, c.cx = cx, c.cy = cy;
  return c;
}

// Intrinsics of an organised cloud recovered from its own points: u = fx·x/z + cx, v = fy·y/z + cy
// by least squares over the finite points (mosd's files carry no calibration).
CameraModel intrinsics_from_cloud(const PointSet& cloud) {
  double sx[5] = {}, sy[5] = {};  // n, Σa, Σa², Σu, Σa·u
  for (int v = 0; v < cloud.height; ++v)
    for (int u = 0; u < cloud.width; ++u) {
      const Eigen::Vector3f& p = cloud.points[static_cast<size_t>(v) * cloud.width + u];
      if (!p.allFinite() || p.z() <= 0) continue;
      const double a = p.x() / p.z(), b = p.y() / p.z();
      sx[0] += 1, sx[1] += a, sx[2] += a * a, sx[3] += u, sx[4] += a * u;
      sy[0] += 1, sy[1] += b, sy[2] += b * b, sy[3] += v, sy[4] += b * v;
    }
  auto solve = [](const double* s, double& f, double& c) {
    f = (s[0] * s[4] - s[1] * s[3]) / (s[0] * s[2] - s[1] * s[1]);
    c = (s[3] - f * s[1]) / s[0];
  };
  CameraModel cam = pinhole(cloud.width, cloud.height, 0, 0, 0, 0);
  solve(sx, cam.fx, cam.cx);
  solve(sy, cam.fy, cam.cy);
  return cam;
}

// ---------------------------------------------------------------- block statistics

// The systematic part of a table residual: the means of square blocks of `block` × `block`
// pixels (aligned to the image grid, at least half of their pixels on the table and within the
// plane fit's 1 cm band), their σ and their span (max − min). residual: metres per pixel, NaN off
// the table.
struct BlockStats {
  size_t blocks = 0;
  double sigma_mm = 0, span_mm = 0;
};

BlockStats block_stats(const std::vector<double>& residual, int w, int h, int block) {
  std::vector<double> means;
  for (int by = 0; by + block <= h; by += block)
    for (int bx = 0; bx + block <= w; bx += block) {
      double s = 0;
      int n = 0;
      for (int y = by; y < by + block; ++y)
        for (int x = bx; x < bx + block; ++x) {
          const double r = residual[static_cast<size_t>(y) * w + x];
          if (std::abs(r) < 0.01) s += r, ++n;  // false for NaN
        }
      if (2 * n >= block * block) means.push_back(1e3 * s / n);
    }
  BlockStats b;
  b.blocks = means.size();
  if (means.empty()) return b;
  double m = 0, m2 = 0;
  for (double v : means) m += v, m2 += v * v;
  m /= static_cast<double>(means.size());
  b.sigma_mm = std::sqrt(std::max(0.0, m2 / static_cast<double>(means.size()) - m * m));
  b.span_mm = *std::max_element(means.begin(), means.end()) - *std::min_element(means.begin(), means.end());
  return b;
}

// Residual image (metres, NaN where `depth` is invalid) of `depth` to its own fitted plane.
std::vector<double> residual_image(const DepthImage& depth, const std::vector<Eigen::Vector3f>& rays, std::vector<double>* pooled_mm) {
  const Plane plane = fit_table_plane(valid_points(depth, rays), 0.01f, 1);
  std::vector<double> r(depth.size(), std::nan(""));
  for (size_t i = 0; i < depth.size(); ++i)
    if (depth.data[i] > 0) {
      r[i] = plane.signed_distance(rays[i] * depth.data[i]);
      if (pooled_mm) pooled_mm->push_back(1e3 * r[i]);
    }
  return r;
}

// A table frame on `plane` (camera frame, normal towards the camera): origin where the optical
// axis meets it, x along the camera's x, z along the normal.
Pose table_frame_on(const Plane& plane) {
  const Eigen::Vector3f n = plane.normal.z() < 0 ? plane.normal : -plane.normal;
  const Eigen::Vector3f o(0, 0, -plane.d / plane.normal.z());
  const Eigen::Vector3f x = (Eigen::Vector3f::UnitX() - Eigen::Vector3f::UnitX().dot(n) * n).normalized();
  Pose T_camera_table = Pose::Identity();
  T_camera_table.linear().col(0) = x;
  T_camera_table.linear().col(1) = n.cross(x);
  T_camera_table.linear().col(2) = n;
  T_camera_table.translation() = o;
  return T_camera_table.inverse();
}

// `clean` with the desk errors of `cfg` (every valid pixel `what`; no reflectance image),
// then its random noise: the real_desk preset on geometry rendered outside the simulator.
DepthImage with_desk_errors(const DepthImage& clean, const Image<float>& cosi, const CameraModel& cam, const Plane& plane,
                            const DepthNoiseConfig& cfg, std::uint64_t unit_seed, std::uint64_t frame_seed,
                            sim::DeskSurface what = sim::DeskSurface::kTable, double time_s = 0) {
  DepthImage biased = clean;
  if (cfg.desk.enabled) {
    const sim::DeskErrors desk(cfg.desk, cam, table_frame_on(plane), 1.6f, 1.0f, unit_seed);
    Image<sim::DeskSurface> surface(clean.width, clean.height, sim::DeskSurface::kNone);
    for (size_t i = 0; i < clean.size(); ++i)
      if (clean.data[i] > 0) surface.data[i] = what;
    desk.apply(clean, surface, {}, time_s, biased);
  }
  return apply_depth_noise(biased, cosi, cam, cfg, frame_seed);
}

// ---------------------------------------------------------------- histogram plot

struct Series {
  std::string name;
  std::vector<double> values_mm;
  cv::Scalar color;
  double bin_mm = 0.25;  // 1 mm for data that is whole millimetres
};

void draw_panel(cv::Mat& img, const cv::Rect& r, const std::string& title, const std::vector<Series>& series,
                double lo_mm, double hi_mm, bool log_y) {
  std::vector<std::vector<double>> dens(series.size());
  double ymax = 0, ymin_log = -4;
  for (size_t s = 0; s < series.size(); ++s) {
    const double bin_mm = series[s].bin_mm;
    // Bins centred on multiples of bin_mm, so that whole-millimetre data falls mid-bin.
    const int nbins = static_cast<int>(std::round((hi_mm - lo_mm) / bin_mm)) + 1;
    dens[s].assign(nbins, 0.0);
    for (double v : series[s].values_mm) {
      const int b = static_cast<int>(std::floor((v - lo_mm) / bin_mm + 0.5));
      if (b >= 0 && b < nbins) dens[s][b] += 1;
    }
    for (double& d : dens[s]) {
      d /= static_cast<double>(series[s].values_mm.size()) * bin_mm;  // probability density, 1/mm
      ymax = std::max(ymax, d);
    }
  }
  const double ymax_log = std::ceil(std::log10(std::max(ymax, 1e-9))) + 1;  // headroom for the legend
  const int left = r.x + 95, right = r.x + r.width - 15, top = r.y + 40, bottom = r.y + r.height - 55;
  const cv::Scalar black(0, 0, 0), grey(200, 200, 200);
  auto px = [&](double mm) { return static_cast<int>(left + (mm - lo_mm) / (hi_mm - lo_mm) * (right - left)); };
  auto py = [&](double d) {
    double t = log_y ? (std::log10(std::max(d, 1e-12)) - ymin_log) / (ymax_log - ymin_log) : d / (1.4 * ymax);
    t = std::clamp(t, 0.0, 1.0);
    return static_cast<int>(bottom - t * (bottom - top));
  };
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  // Grid and ticks.
  for (double mm = lo_mm; mm <= hi_mm + 1e-9; mm += 2) {
    cv::line(img, {px(mm), top}, {px(mm), bottom}, grey, 1);
    cv::line(img, {px(mm), bottom}, {px(mm), bottom + 5}, black, 1);
    const std::string t = std::to_string(static_cast<int>(std::round(mm)));
    cv::putText(img, t, {px(mm) - 6 * static_cast<int>(t.size()) / 2 - 3, bottom + 22}, font, 0.5, black, 1, cv::LINE_AA);
  }
  std::vector<double> yticks;
  if (log_y) {
    for (double e = ymin_log; e <= ymax_log + 1e-9; e += 1) yticks.push_back(std::pow(10.0, e));
  } else {
    const double step = ymax > 0.4 ? 0.1 : ymax > 0.2 ? 0.05 : 0.02;
    for (double d = 0; d <= 1.4 * ymax; d += step) yticks.push_back(d);
  }
  for (double d : yticks) {
    cv::line(img, {left, py(d)}, {right, py(d)}, grey, 1);
    char buf[32];
    if (log_y)
      std::snprintf(buf, sizeof buf, "1e%d", static_cast<int>(std::round(std::log10(d))));
    else
      std::snprintf(buf, sizeof buf, "%.2f", d);
    cv::putText(img, buf, {left - 50, py(d) + 5}, font, 0.45, black, 1, cv::LINE_AA);
  }
  cv::rectangle(img, {left, top}, {right, bottom}, black, 1);
  // Curves: step outlines of the histograms.
  for (size_t s = 0; s < series.size(); ++s) {
    std::vector<cv::Point> poly;
    const double bin_mm = series[s].bin_mm;
    const int nbins = static_cast<int>(dens[s].size());
    for (int b = 0; b < nbins; ++b) {
      const double d = dens[s][b];
      if (log_y && d <= 0) {
        if (poly.size() > 1) cv::polylines(img, poly, false, series[s].color, 2, cv::LINE_AA);
        poly.clear();
        continue;
      }
      poly.emplace_back(px(std::max(lo_mm, lo_mm + (b - 0.5) * bin_mm)), py(d));
      poly.emplace_back(px(std::min(hi_mm, lo_mm + (b + 0.5) * bin_mm)), py(d));
    }
    if (poly.size() > 1) cv::polylines(img, poly, false, series[s].color, 2, cv::LINE_AA);
  }
  // Labels.
  cv::putText(img, title, {left, r.y + 25}, font, 0.6, black, 1, cv::LINE_AA);
  cv::putText(img, "residual to the fitted plane [mm]", {(left + right) / 2 - 140, bottom + 45}, font, 0.55, black, 1,
              cv::LINE_AA);
  const std::string ylabel = log_y ? "density [1/mm], log" : "density [1/mm]";
  cv::Mat label(24, 200, CV_8UC3, cv::Scalar(255, 255, 255));  // drawn flat, then turned
  cv::putText(label, ylabel, {2, 17}, font, 0.5, black, 1, cv::LINE_AA);
  cv::Mat rotated;
  cv::rotate(label, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
  rotated.copyTo(img(cv::Rect(r.x + 8, (top + bottom) / 2 - 100, rotated.cols, rotated.rows)));
  // Legend.
  int ly = top + 20;
  for (const auto& s : series) {
    cv::rectangle(img, {left + 8, ly - 14}, {left + 330, ly + 6}, cv::Scalar(255, 255, 255), cv::FILLED);
    cv::line(img, {left + 12, ly - 5}, {left + 42, ly - 5}, s.color, 3, cv::LINE_AA);
    cv::putText(img, s.name, {left + 50, ly}, font, 0.45, black, 1, cv::LINE_AA);
    ly += 22;
  }
}

// ---------------------------------------------------------------- the comparisons

double thread_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

std::string fmt(double v, int prec = 2) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return buf;
}

struct SceneRow {
  std::string name;
  size_t points = 0;
  double distance_m = 0, tilt_deg = 0;
  ResidualStats real, sim_v1, sim_v2;
  // Block statistics of the residual image: real, sim v1, sim v2 (today's default), sim real_desk.
  BlockStats b16[4], b64[4];
};

CameraModel read_kinect2_ir(const fs::path& yaml) {
  cv::FileStorage fsr(yaml.string(), cv::FileStorage::READ);
  if (!fsr.isOpened()) throw std::runtime_error(yaml.string() + ": cannot open");
  cv::Mat K, D;
  fsr["cameraMatrix"] >> K;
  fsr["distortionCoefficients"] >> D;
  if (K.rows != 3 || K.cols != 3 || D.total() < 5) throw std::runtime_error(yaml.string() + ": no cameraMatrix/distortionCoefficients");
  CameraModel c = pinhole(512, 424, K.at<double>(0, 0), K.at<double>(1, 1), K.at<double>(0, 2), K.at<double>(1, 2));
  c.distortion = {D.at<double>(0), D.at<double>(1), D.at<double>(2), D.at<double>(3), D.at<double>(4)};
  return c;
}

// Per-pixel sample std over frames (all valid) binned by mean depth, 10 cm bins.
struct TemporalBin {
  double lo_m = 0;
  size_t n = 0;
  double median_std_mm = 0, mean_std_mm = 0;
};

std::vector<TemporalBin> temporal_noise(const std::vector<DepthImage>& frames, const std::vector<std::uint8_t>& mask) {
  std::vector<std::vector<double>> by_bin(50);
  for (size_t i = 0; i < frames[0].data.size(); ++i) {
    if (!mask[i]) continue;
    double s = 0, s2 = 0;
    bool ok = true;
    for (const auto& f : frames) {
      const double z = f.data[i];
      if (!(z > 0)) ok = false;
      s += z, s2 += z * z;
    }
    if (!ok) continue;
    const double n = static_cast<double>(frames.size()), mean = s / n;
    const double var = std::max(0.0, (s2 - n * mean * mean) / (n - 1));
    const int b = static_cast<int>(mean / 0.1);
    if (b >= 0 && b < 50) by_bin[b].push_back(1e3 * std::sqrt(var));
  }
  std::vector<TemporalBin> out;
  for (int b = 0; b < 50; ++b) {
    if (by_bin[b].size() < 500) continue;  // too few pixels for a stable median
    TemporalBin t;
    t.lo_m = 0.1 * b;
    t.n = by_bin[b].size();
    double sum = 0;
    for (double v : by_bin[b]) sum += v;
    t.mean_std_mm = sum / static_cast<double>(t.n);
    t.median_std_mm = median(by_bin[b]);
    out.push_back(t);
  }
  return out;
}

// Pixels away from depth edges: valid, and no 4-neighbour more than 2 cm away in `depth`. At
// edges a camera motion of a fraction of a pixel changes the depth by centimetres.
std::vector<std::uint8_t> smooth_mask(const DepthImage& depth) {
  std::vector<std::uint8_t> m(depth.size(), 0);
  const int w = depth.width;
  for (int y = 1; y + 1 < depth.height; ++y)
    for (int x = 1; x + 1 < w; ++x) {
      const size_t i = static_cast<size_t>(y) * w + x;
      const float z = depth.data[i];
      bool ok = z > 0;
      for (size_t j : {i - 1, i + 1, i - w, i + w}) ok = ok && depth.data[j] > 0 && std::abs(depth.data[j] - z) < 0.02f;
      m[i] = ok;
    }
  return m;
}

// The pcl_grabber_seq camera moves a little between frames (the frame differences are a smooth
// tilt of a few mm, not noise). Remove a small rigid motion per frame: the depth change of a
// small rotation ω and translation t is Δz ≈ t_z + z·(ω_x·ȳ − ω_y·x̄) with x̄, ȳ the normalised
// image coordinates, so fit Δz = p0 + p1·z + p2·z·x̄ + p3·z·ȳ against `reference` by least
// squares (twice, the second time without residuals over 5 mm) and subtract it.
std::vector<DepthImage> remove_camera_motion(const std::vector<DepthImage>& frames, const DepthImage& reference,
                                             const std::vector<std::uint8_t>& mask,
                                             const std::vector<Eigen::Vector3f>& rays) {
  std::vector<DepthImage> out;
  for (const DepthImage& f : frames) {
    Eigen::Vector4d p = Eigen::Vector4d::Zero();
    for (int pass = 0; pass < 2; ++pass) {
      Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
      Eigen::Vector4d b = Eigen::Vector4d::Zero();
      for (size_t i = 0; i < f.size(); ++i) {
        if (!mask[i] || !(f.data[i] > 0)) continue;
        const double z = reference.data[i], dz = f.data[i] - z;
        const Eigen::Vector4d a(1, z, z * rays[i].x(), z * rays[i].y());
        if (std::abs(dz - a.dot(p)) > (pass == 0 ? 0.015 : 0.005)) continue;
        A += a * a.transpose();
        b += a * dz;
      }
      p = A.ldlt().solve(b);
    }
    DepthImage g = f;
    for (size_t i = 0; i < g.size(); ++i) {
      if (!(g.data[i] > 0)) continue;
      const double z = reference.data[i] > 0 ? reference.data[i] : g.data[i];
      g.data[i] -= static_cast<float>(Eigen::Vector4d(1, z, z * rays[i].x(), z * rays[i].y()).dot(p));
    }
    out.push_back(std::move(g));
  }
  return out;
}

// |cos| of the incidence angle of an organised depth image, from the normal of its neighbours'
// points (central differences); 1 where a neighbour is missing.
Image<float> cos_from_depth(const DepthImage& depth, const std::vector<Eigen::Vector3f>& rays) {
  Image<float> c(depth.width, depth.height, 1.0f);
  const int w = depth.width;
  for (int y = 1; y + 1 < depth.height; ++y)
    for (int x = 1; x + 1 < w; ++x) {
      const size_t i = static_cast<size_t>(y) * w + x;
      const float zl = depth.data[i - 1], zr = depth.data[i + 1], zu = depth.data[i - w], zd = depth.data[i + w];
      if (!(depth.data[i] > 0 && zl > 0 && zr > 0 && zu > 0 && zd > 0)) continue;
      const Eigen::Vector3f n = (rays[i + 1] * zr - rays[i - 1] * zl).cross(rays[i + w] * zd - rays[i - w] * zu);
      if (n.norm() < 1e-12f) continue;
      c.data[i] = std::abs(n.normalized().dot(rays[i].normalized()));
    }
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: " << argv[0] << " OUT_DIR [DATA_DIR]\n";
    return 2;
  }
  const fs::path out_dir = argv[1];
  const fs::path data = argc > 2 ? fs::path(argv[2]) : fs::path(FLOWPUT_SHARED_DATA_DIR);
  fs::create_directories(out_dir);
  if (!fs::exists(data / "mosd")) {
    std::cerr << "noise_compare_bench: no real data at " << data << " (expected mosd/, pcl_grabber_seq/, kinect2_calib/)\n";
    return 1;
  }
  const DepthNoiseConfig v1 = kinect_v1_like();
  const DepthNoiseConfig v2;  // the default: Kinect v2
  std::ostringstream md;

  // ---- mosd: table plane residuals, real vs simulated.
  std::vector<SceneRow> rows;
  std::vector<double> pooled_real, pooled_v1, pooled_v2, pooled_desk;
  const DepthNoiseConfig desk = depth_noise_preset("real_desk");
  constexpr std::uint64_t kUnitSeed = 1, kUnits = 8;
  std::vector<std::vector<double>> unit_b16(kUnits), unit_b64(kUnits);  // per unit, per scene
  std::vector<std::string> scenes = {"test2", "test18", "test26", "test35", "test45", "test50", "test63"};
  CameraModel mosd_cam;
  for (size_t s = 0; s < scenes.size(); ++s) {
    const PointSet cloud = load_pcd((data / "mosd" / (scenes[s] + ".pcd")).string());
    if (!cloud.organized() || cloud.labels.size() != cloud.size())
      throw std::runtime_error(scenes[s] + ": expected an organised, labelled cloud");
    const CameraModel cam = intrinsics_from_cloud(cloud);
    if (s == 0) mosd_cam = cam;
    std::vector<Eigen::Vector3f> table;
    std::vector<std::uint8_t> mask(cloud.size(), 0);
    for (size_t i = 0; i < cloud.size(); ++i)
      if (cloud.labels[i] >= 1 && cloud.labels[i] <= 9 && cloud.points[i].allFinite()) {
        table.push_back(cloud.points[i]);
        mask[i] = 1;
      }
    SceneRow row;
    row.name = scenes[s];
    row.points = table.size();
    const Plane plane = fit_table_plane(table, 0.01f, 1);
    row.real = stats_of(residuals(table, plane));
    row.distance_m = std::abs(plane.d);
    row.tilt_deg = std::acos(std::min(1.0f, std::abs(plane.normal.z()))) * 180.0 / M_PI;
    for (double r : residuals(table, plane)) pooled_real.push_back(1e3 * r);

    // The same plane and pixels, rendered clean and made noisy.
    DepthImage clean;
    Image<float> cosi;
    render_plane(cam, plane, mask, clean, cosi);
    const auto rays = pixel_rays(cam);
    for (int model = 0; model < 2; ++model) {
      const DepthImage noisy = apply_depth_noise(clean, cosi, cam, model == 0 ? v1 : v2, 100 + s);
      const auto pts = valid_points(noisy, rays);
      const Plane fitted = fit_table_plane(pts, 0.01f, 1);
      const auto r = residuals(pts, fitted);
      (model == 0 ? row.sim_v1 : row.sim_v2) = stats_of(r);
      for (double v : r) (model == 0 ? pooled_v1 : pooled_v2).push_back(1e3 * v);
      const auto image = residual_image(noisy, rays, nullptr);
      row.b16[1 + model] = block_stats(image, cam.width, cam.height, 16);
      row.b64[1 + model] = block_stats(image, cam.width, cam.height, 64);
    }
    // Block statistics: the real residual image, and real_desk on the same pixels (one camera
    // unit for all seven scenes, as mosd's were recorded with one camera).
    std::vector<double> real_image(cloud.size(), std::nan(""));
    for (size_t i = 0; i < cloud.size(); ++i)
      if (mask[i]) real_image[i] = plane.signed_distance(cloud.points[i]);
    row.b16[0] = block_stats(real_image, cam.width, cam.height, 16);
    row.b64[0] = block_stats(real_image, cam.width, cam.height, 64);
    {
      const DepthImage noisy = with_desk_errors(clean, cosi, cam, plane, desk, sim::mix_seed(kUnitSeed, 3), 300 + s);
      const auto image = residual_image(noisy, rays, &pooled_desk);
      row.b16[3] = block_stats(image, cam.width, cam.height, 16);
      row.b64[3] = block_stats(image, cam.width, cam.height, 64);
    }
    // Other units of the preset: the same statistics, to show their spread.
    for (std::uint64_t u = 0; u < kUnits; ++u) {
      const DepthImage noisy = with_desk_errors(clean, cosi, cam, plane, desk, sim::mix_seed(kUnitSeed + 1 + u, 3), 400 + s);
      const auto image = residual_image(noisy, rays, nullptr);
      unit_b16[u].push_back(block_stats(image, cam.width, cam.height, 16).sigma_mm);
      unit_b64[u].push_back(block_stats(image, cam.width, cam.height, 64).span_mm);
    }
    rows.push_back(row);
    std::cerr << scenes[s] << ": " << row.points << " table points at " << fmt(row.distance_m) << " m, real RMS "
              << fmt(row.real.rms_mm) << " p99 " << fmt(row.real.p99_mm) << " | sim v1 RMS " << fmt(row.sim_v1.rms_mm)
              << " p99 " << fmt(row.sim_v1.p99_mm) << "\n";
  }

  md << "## Depth noise: simulated vs real\n\n"
     << "Generated by `bench/noise_compare_bench` (model: `src/sim/depth_noise.hpp`). Residuals are orthogonal\n"
     << "distances to a plane fitted by RANSAC (1 cm band) and least squares on its inliers; σ, RMS, p99 and max are\n"
     << "over all labelled table points (p99 and max of |residual|). The simulated rows render the fitted plane\n"
     << "analytically at the same pixels through the same intrinsics (mosd: fx = " << fmt(mosd_cam.fx, 1)
     << ", fy = " << fmt(mosd_cam.fy, 1) << ", cx = " << fmt(mosd_cam.cx, 1) << ", cy = " << fmt(mosd_cam.cy, 1)
     << " px,\nrecovered from the organised clouds), apply the noise model and fit again.\n\n"
     << "### Table plane, mosd (Kinect v1 / Xtion, real) vs `kinect_v1_like()` and the default v2 model\n\n"
     << "| scene | table points | camera–plane distance [m] | tilt [°] | real σ | real RMS | real p99 | sim v1 σ | sim v1 RMS | sim v1 p99 | sim v2 RMS | sim v2 p99 |\n"
     << "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const auto& r : rows)
    md << "| " << r.name << " | " << r.points << " | " << fmt(r.distance_m) << " | " << fmt(r.tilt_deg, 1) << " | "
       << fmt(r.real.sigma_mm) << " | " << fmt(r.real.rms_mm) << " | " << fmt(r.real.p99_mm) << " | "
       << fmt(r.sim_v1.sigma_mm) << " | " << fmt(r.sim_v1.rms_mm) << " | " << fmt(r.sim_v1.p99_mm) << " | "
       << fmt(r.sim_v2.rms_mm) << " | " << fmt(r.sim_v2.p99_mm) << " |\n";
  const ResidualStats pr = stats_of([&] { std::vector<double> v; for (double x : pooled_real) v.push_back(1e-3 * x); return v; }());
  const ResidualStats p1 = stats_of([&] { std::vector<double> v; for (double x : pooled_v1) v.push_back(1e-3 * x); return v; }());
  const ResidualStats p2 = stats_of([&] { std::vector<double> v; for (double x : pooled_v2) v.push_back(1e-3 * x); return v; }());
  md << "| **all** | " << pr.n << " | | | " << fmt(pr.sigma_mm) << " | " << fmt(pr.rms_mm) << " | " << fmt(pr.p99_mm)
     << " | " << fmt(p1.sigma_mm) << " | " << fmt(p1.rms_mm) << " | " << fmt(p1.p99_mm) << " | " << fmt(p2.rms_mm)
     << " | " << fmt(p2.p99_mm) << " |\n\n"
     << "All values in mm. Published for these frames: 1.5–1.8 mm RMS, p99 4.5–5.6 mm.\n\n";

  // ---- Block statistics: the part of the residual that does not average away.
  auto median_of = [&](int stat, int col) {
    std::vector<double> v;
    for (const auto& r : rows) v.push_back(stat == 16 ? r.b16[col].sigma_mm : r.b64[col].span_mm);
    return median(v);
  };
  auto range_of = [&](int stat, int col) {
    double lo = 1e9, hi = -1e9;
    for (const auto& r : rows) {
      const double v = stat == 16 ? r.b16[col].sigma_mm : r.b64[col].span_mm;
      lo = std::min(lo, v), hi = std::max(hi, v);
    }
    return fmt(lo) + "–" + fmt(hi);
  };
  md << "### Block statistics of the table residual, mosd: real vs simulated\n\n"
     << "The same residual images (table pixels, best plane removed), cut into blocks aligned to the image grid;\n"
     << "a block counts when at least half of its pixels are table within the fit's 1 cm band. **σ16**: the σ of the means of the 16 × 16-pixel\n"
     << "blocks; **span64**: max − min of the means of the 64 × 64-pixel blocks across one table. White noise of the\n"
     << "real σ would give about 0.1 mm for σ16: what is left is fixed in the image or on the table. Simulated on\n"
     << "the same pixels and plane: `kinect_v1` and `kinect_v2` (today's default: random noise only) and\n"
     << "`real_desk` (the v2 noise plus the desk errors of `src/sim/desk_errors.hpp`; one camera unit for all seven\n"
     << "scenes, as mosd was recorded with one camera; the table frame centred where the optical axis meets the\n"
     << "plane, 1.6 × 1.0 m).\n\n"
     << "| scene | 16-px blocks | real σ16 | sim v1 σ16 | sim v2 σ16 | sim real_desk σ16 | 64-px blocks | real span64 | sim v1 span64 | sim v2 span64 | sim real_desk span64 |\n"
     << "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const auto& r : rows)
    md << "| " << r.name << " | " << r.b16[0].blocks << " | " << fmt(r.b16[0].sigma_mm) << " | " << fmt(r.b16[1].sigma_mm) << " | "
       << fmt(r.b16[2].sigma_mm) << " | " << fmt(r.b16[3].sigma_mm) << " | " << r.b64[0].blocks << " | " << fmt(r.b64[0].span_mm)
       << " | " << fmt(r.b64[1].span_mm) << " | " << fmt(r.b64[2].span_mm) << " | " << fmt(r.b64[3].span_mm) << " |\n";
  md << "| **median** | | " << fmt(median_of(16, 0)) << " | " << fmt(median_of(16, 1)) << " | " << fmt(median_of(16, 2)) << " | "
     << fmt(median_of(16, 3)) << " | | " << fmt(median_of(64, 0)) << " | " << fmt(median_of(64, 1)) << " | " << fmt(median_of(64, 2))
     << " | " << fmt(median_of(64, 3)) << " |\n"
     << "| **range** | | " << range_of(16, 0) << " | " << range_of(16, 1) << " | " << range_of(16, 2) << " | " << range_of(16, 3)
     << " | | " << range_of(64, 0) << " | " << range_of(64, 1) << " | " << range_of(64, 2) << " | " << range_of(64, 3) << " |\n\n";
  // Pass: the median over the scenes within 25 % of the real median.
  auto verdict = [&](int stat, int col) {
    const double real = median_of(stat, 0), sim = median_of(stat, col);
    const double ratio = sim / real;
    return fmt(sim) + " vs " + fmt(real) + " mm (" + fmt(100 * (ratio - 1), 0) + " %): " + (std::abs(ratio - 1) <= 0.25 ? "**pass**" : "**fail**");
  };
  md << "Target: the simulated median within 25 % of the real median.\n\n"
     << "| statistic | sim v2 (today) | sim real_desk |\n|---|---|---|\n"
     << "| σ16 | " << verdict(16, 2) << " | " << verdict(16, 3) << " |\n"
     << "| span64 | " << verdict(64, 2) << " | " << verdict(64, 3) << " |\n\n";
  {
    std::vector<double> u16, u64;
    for (std::uint64_t u = 0; u < kUnits; ++u) u16.push_back(median(unit_b16[u])), u64.push_back(median(unit_b64[u]));
    int pass = 0;
    for (std::uint64_t u = 0; u < kUnits; ++u)
      pass += std::abs(u16[u] / median_of(16, 0) - 1) <= 0.25 && std::abs(u64[u] / median_of(64, 0) - 1) <= 0.25;
    md << "Over " << kUnits << " other units of `real_desk` (other bias fields and warps, the same scenes): median σ16 per unit "
       << fmt(*std::min_element(u16.begin(), u16.end())) << "–" << fmt(*std::max_element(u16.begin(), u16.end()))
       << " mm, median span64 per unit " << fmt(*std::min_element(u64.begin(), u64.end())) << "–"
       << fmt(*std::max_element(u64.begin(), u64.end())) << " mm; " << pass << " of " << kUnits
       << " units within 25 % of the real medians on both.\n\n";
  }

  // ---- pcl_grabber_seq: temporal noise.
  std::vector<fs::path> tiffs;
  for (const auto& e : fs::directory_iterator(data / "pcl_grabber_seq")) {
    const std::string name = e.path().filename().string();
    if (name.size() > 11 && name.substr(name.size() - 11) == "_depth.tiff") tiffs.push_back(e.path());
  }
  std::sort(tiffs.begin(), tiffs.end());  // the names are timestamps
  std::vector<DepthImage> real_frames;
  for (const auto& path : tiffs) {
    const cv::Mat m = cv::imread(path.string(), cv::IMREAD_ANYDEPTH);
    if (m.empty() || m.type() != CV_16UC1) throw std::runtime_error(path.string() + ": expected a 16-bit depth TIFF");
    DepthImage d(m.cols, m.rows, 0.0f);
    for (int y = 0; y < m.rows; ++y)
      for (int x = 0; x < m.cols; ++x) d.at(x, y) = 1e-3f * m.at<std::uint16_t>(y, x);
    real_frames.push_back(std::move(d));
  }
  if (real_frames.size() != 3) throw std::runtime_error("pcl_grabber_seq: expected three depth TIFFs");
  const CameraModel grab_cam = pinhole(640, 480, 525, 525, 320, 240);  // from the recording's XML
  // Clean stand-in for the simulation: the per-pixel median of the three frames.
  DepthImage med(640, 480, 0.0f);
  for (size_t i = 0; i < med.data.size(); ++i) {
    float a = real_frames[0].data[i], b = real_frames[1].data[i], c = real_frames[2].data[i];
    if (a > 0 && b > 0 && c > 0) med.data[i] = std::max(std::min(a, b), std::min(std::max(a, b), c));
  }
  const auto grab_rays = pixel_rays(grab_cam);
  const Image<float> grab_cos = cos_from_depth(med, grab_rays);
  std::vector<DepthImage> sim1_frames, sim2_frames, sim3_frames;
  // real_desk: the scene is no table, so bias and drift only (frames 1/30 s apart), on a plane
  // fitted to it for the desk's frame.
  const Plane grab_plane = fit_table_plane(valid_points(med, grab_rays), 0.05f, 1);
  for (std::uint64_t k = 0; k < 3; ++k) {
    sim1_frames.push_back(apply_depth_noise(med, grab_cos, grab_cam, v1, 1000 + k));
    sim2_frames.push_back(apply_depth_noise(med, grab_cos, grab_cam, v2, 2000 + k));
    sim3_frames.push_back(with_desk_errors(med, grab_cos, grab_cam, grab_plane, desk, sim::mix_seed(kUnitSeed, 3), 2000 + k,
                                           sim::DeskSurface::kOther, static_cast<double>(k) / 30));
  }
  const std::vector<std::uint8_t> smooth = smooth_mask(med);
  const auto t_raw = temporal_noise(real_frames, smooth);
  // The same processing for real and simulated frames.
  const auto t_real = temporal_noise(remove_camera_motion(real_frames, med, smooth, grab_rays), smooth);
  const auto t_v1 = temporal_noise(remove_camera_motion(sim1_frames, med, smooth, grab_rays), smooth);
  const auto t_v2 = temporal_noise(remove_camera_motion(sim2_frames, med, smooth, grab_rays), smooth);
  const auto t_desk = temporal_noise(remove_camera_motion(sim3_frames, med, smooth, grab_rays), smooth);
  auto find_bin = [](const std::vector<TemporalBin>& bins, double lo) -> const TemporalBin* {
    for (const auto& b : bins)
      if (std::abs(b.lo_m - lo) < 1e-6) return &b;
    return nullptr;
  };
  // The v1's depth step at z: one disparity step of d = fb / z is z² × step / fb.
  auto disparity_step_mm = [&](double z) { return 1e3 * z * z * v1.disparity_step_px / v1.focal_baseline_px_m; };
  md << "### Temporal noise, pcl_grabber_seq (Kinect v1, three frames)\n\n"
     << "Per-pixel sample std over the three frames, in 10 cm bins of mean depth (bins with at least 500 pixels),\n"
     << "over pixels valid in all three and at least a pixel away from depth edges (no 4-neighbour 2 cm away).\n"
     << "The camera moves slightly between these frames: the raw frame differences are a smooth tilt of several mm\n"
     << "(\"raw\" column). So each frame is first corrected by a fitted small rigid motion (Δz = p0 + p1·z +\n"
     << "p2·z·x̄ + p3·z·ȳ, least squares, robust), the same processing for the real and the simulated frames.\n"
     << "The simulation makes three noisy frames from the per-pixel median of the real ones (incidence from its\n"
     << "normals). With three samples the median sample std of Gaussian noise is 0.83 σ (√(ln 4 / 2)); the v1's\n"
     << "disparity steps (" << fmt(disparity_step_mm(0.7), 1) << " mm at 0.7 m, " << fmt(disparity_step_mm(1.2), 1)
     << " mm at 1.2 m: z² × " << v1.disparity_step_px << " px / " << v1.focal_baseline_px_m
     << " px·m, kinect_v1_like()) make the per-pixel std come in\n"
     << "discrete values, so the mean is given too. Nguyen et al.'s σ_z at the bin centre is for reference. `real_desk`\n"
     << "(bias and drift over the three frames; the v2 noise) must not add temporal noise: its errors are fixed or slow.\n\n"
     << "| depth [m] | pixels | raw real median | real median | real mean | sim v1 median | sim v1 mean | sim v2 median | sim v2 mean | sim real_desk median | sim real_desk mean | σ_z Nguyen |\n"
     << "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const auto& b : t_real) {
    const TemporalBin* raw = find_bin(t_raw, b.lo_m);
    const TemporalBin* s1 = find_bin(t_v1, b.lo_m);
    const TemporalBin* s2 = find_bin(t_v2, b.lo_m);
    const TemporalBin* s3 = find_bin(t_desk, b.lo_m);
    const double zc = b.lo_m + 0.05;
    md << "| " << fmt(b.lo_m, 1) << "–" << fmt(b.lo_m + 0.1, 1) << " | " << b.n << " | "
       << (raw ? fmt(raw->median_std_mm) : "–") << " | " << fmt(b.median_std_mm) << " | "
       << fmt(b.mean_std_mm) << " | " << (s1 ? fmt(s1->median_std_mm) : "–") << " | " << (s1 ? fmt(s1->mean_std_mm) : "–")
       << " | " << (s2 ? fmt(s2->median_std_mm) : "–") << " | " << (s2 ? fmt(s2->mean_std_mm) : "–") << " | "
       << (s3 ? fmt(s3->median_std_mm) : "–") << " | " << (s3 ? fmt(s3->mean_std_mm) : "–") << " | " << fmt(1.2 + 1.9 * (zc - 0.4) * (zc - 0.4)) << " |\n";
  }
  md << "\nAll values in mm.\n\n";

  // ---- Default v2 model: bare table at 0.95 m and a surface at 1 m, through the real v2 calibrations.
  md << "### Default model (Kinect v2) against the paper\n\n"
     << "A plane perpendicular to the optical axis filling the whole 512×424 frame, through the IR calibrations of\n"
     << "two real Kinect v2 units (`kinect2_calib/*/calib_ir.yaml`, with distortion), 20 noisy frames each;\n"
     << "residual = measured z − true z. \"max\" is the worst |residual| over each whole frame, averaged and worst\n"
     << "over the 20 frames. The paper: the bare table at ~0.95 m scatters \"by up to 1 cm\" (§4.1.2); \"about ±5 mm at\n"
     << "a distance of 1 m\" (§9.1).\n\n"
     << "| unit | distance [m] | σ centre (axial_sigma) | σ all | RMS | p99 | p99.9 | within ±5 mm | max, mean of frames | max, worst frame |\n"
     << "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  std::vector<double> v2_table_mm;
  double time_ms = 0, wall_ms = 0;
  CameraModel timing_cam;
  DepthImage timing_clean;
  Image<float> timing_cos;
  for (const auto& unit : {"196605135147", "299150235147"}) {
    const fs::path yaml = data / "kinect2_calib" / unit / "calib_ir.yaml";
    if (!fs::exists(yaml)) continue;
    const CameraModel cam = read_kinect2_ir(yaml);
    for (float dist : {0.95f, 1.0f}) {
      DepthImage clean;
      Image<float> cosi;
      render_plane(cam, Plane::from_point_normal({0, 0, dist}, {0, 0, -1}), {}, clean, cosi);
      std::vector<double> all;
      double max_sum = 0, max_worst = 0;
      size_t within = 0;
      for (std::uint64_t k = 0; k < 20; ++k) {
        const DepthImage noisy = apply_depth_noise(clean, cosi, cam, v2, k);
        double frame_max = 0;
        for (size_t i = 0; i < noisy.data.size(); ++i) {
          if (!(noisy.data[i] > 0)) continue;
          const double r = noisy.data[i] - clean.data[i];
          all.push_back(r);
          frame_max = std::max(frame_max, std::abs(r));
          within += std::abs(r) <= 0.005 + 1e-6;
          if (dist == 0.95f && k < 5) v2_table_mm.push_back(1e3 * r);
        }
        max_sum += frame_max;
        max_worst = std::max(max_worst, frame_max);
      }
      const ResidualStats st = stats_of(all);
      std::vector<double> a;
      for (double r : all) a.push_back(std::abs(r));
      const size_t k999 = static_cast<size_t>(0.999 * static_cast<double>(a.size()));
      std::nth_element(a.begin(), a.begin() + static_cast<long>(k999), a.end());
      md << "| " << unit << " | " << fmt(dist) << " | " << fmt(1e3 * axial_sigma(v2, dist, 1.0f, 0.0f)) << " | "
         << fmt(st.sigma_mm) << " | " << fmt(st.rms_mm) << " | " << fmt(st.p99_mm) << " | " << fmt(1e3 * a[k999]) << " | "
         << fmt(100.0 * static_cast<double>(within) / static_cast<double>(all.size()), 2) << " % | "
         << fmt(1e3 * max_sum / 20) << " | " << fmt(1e3 * max_worst) << " |\n";
      if (timing_clean.empty()) timing_cam = cam, timing_clean = clean, timing_cos = cosi;
    }
  }

  // ---- Timing: one 512×424 frame.
  {
    std::vector<double> ms, wall;
    for (int i = 0; i < 100; ++i) {
      const double t0 = thread_cpu_ms();
      const auto w0 = std::chrono::steady_clock::now();
      const DepthImage noisy = apply_depth_noise(timing_clean, timing_cos, timing_cam, v2, static_cast<std::uint64_t>(i));
      const auto w1 = std::chrono::steady_clock::now();
      const double t1 = thread_cpu_ms();
      if (noisy.empty()) return 1;
      ms.push_back(t1 - t0);
      wall.push_back(std::chrono::duration<double, std::milli>(w1 - w0).count());
    }
    time_ms = median(ms);
    wall_ms = median(wall);
  }
  md << "\nAll values in mm. `apply_depth_noise` on a 512×424 frame (the 0.95 m table, all effects on): "
     << fmt(time_ms, 2) << " ms of thread CPU time, " << fmt(wall_ms, 2)
     << " ms wall (medians of 100 runs, one core;\nwall time includes waiting for other jobs on a shared machine).\n\n"
     << "Histograms: `noise_hist.png` (pooled mosd table residuals, real vs simulated with `kinect_v1` and\n"
     << "`real_desk`, and the default v2 model on the bare table at 0.95 m).\n";

  // ---- Plot.
  cv::Mat img(520, 1400, CV_8UC3, cv::Scalar(255, 255, 255));
  const std::vector<Series> series = {
      {"real, mosd tables (Kinect v1)", pooled_real, cv::Scalar(30, 30, 30), 0.25},
      {"sim kinect_v1_like(), same geometry", pooled_v1, cv::Scalar(40, 40, 220), 0.25},
      {"sim real_desk, same geometry", pooled_desk, cv::Scalar(40, 160, 40), 0.25},
      {"sim default (v2), bare table 0.95 m (1 mm bins)", v2_table_mm, cv::Scalar(200, 120, 20), 1.0},
  };
  draw_panel(img, cv::Rect(0, 0, 700, 520), "Table residuals, 7 mosd scenes pooled (linear)", series, -10, 10, false);
  draw_panel(img, cv::Rect(700, 0, 700, 520), "Table residuals, 7 mosd scenes pooled (log)", series, -10, 10, true);
  cv::imwrite((out_dir / "noise_hist.png").string(), img);
  std::ofstream(out_dir / "noise_compare.md") << md.str();
  std::cout << md.str();
  return 0;
}
