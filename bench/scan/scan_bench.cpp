// Scanning a tangible (§3): scan_toy_car scanned by perception::Scanner, compared with the true
// mesh (Chamfer distance), and a picture of the scanned cloud coloured by its distance to the
// mesh beside the mesh's own samples. Usage: scan_bench WORK_DIR [IMG_DIR]; writes
// WORK_DIR/scan.md (the Markdown section) and IMG_DIR/scan_toy_car.png.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "io/surface_sampling.hpp"
#include "perception/scan.hpp"
#include "sim/simulator.hpp"

using namespace flowput;

namespace {

// Orthographic views (top: x-y, front: x-z, side: y-z) of points, coloured by `value` (mm, 0..3).
void draw(cv::Mat& img, int x0, const std::vector<Eigen::Vector3f>& pts, const std::vector<float>* value, const char* title) {
  const float s = 2200;  // pixels per metre
  const int w = 360;
  const int rows[3][2] = {{0, 1}, {0, 2}, {1, 2}};
  const char* names[3] = {"top", "front", "side"};
  for (int v = 0; v < 3; ++v) {
    const int y0 = 40 + v * 260;
    cv::putText(img, std::string(title) + " - " + names[v], {x0 + 10, y0 - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
    std::vector<size_t> order(pts.size());
    for (size_t i = 0; i < pts.size(); ++i) order[i] = i;
    // Draw far points first (painter's order along the hidden axis).
    const int hidden = 3 - rows[v][0] - rows[v][1];
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return v == 0 ? pts[a][hidden] < pts[b][hidden] : pts[a][hidden] > pts[b][hidden]; });
    for (size_t i : order) {
      const Eigen::Vector3f& p = pts[i];
      const int u = x0 + w / 2 + static_cast<int>(p[rows[v][0]] * s);
      const int y = y0 + (v == 0 ? 110 - static_cast<int>(p[rows[v][1]] * s) : 200 - static_cast<int>(p[rows[v][1]] * s));
      cv::Scalar c(120, 120, 120);
      if (value) {
        const float t = std::clamp((*value)[i] / 3.0f, 0.0f, 1.0f);  // 0 mm blue-green, 3 mm red
        c = cv::Scalar(255 * (1 - t), 200 * (1 - t) + 40, 255 * t);
      }
      cv::circle(img, {u, y}, 1, c, -1);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  const std::filesystem::path work = argc > 1 ? argv[1] : ".";
  const std::filesystem::path img_dir = argc > 2 ? argv[2] : work;
  std::filesystem::create_directories(work);
  std::filesystem::create_directories(img_dir);
  const sim::Simulator sim(sim::load_scenario(sim::resolve_scenario("scan_toy_car")));
  perception::Scanner scanner(sim.depth_camera(), sim.T_table_camera());
  std::vector<double> ms;
  Pose T_first = Pose::Identity();
  bool first = true;
  BopFrame f;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < sim.num_frames(); ++i) {
    sim.frame(i, f);
    const perception::ScanFrameResult r = scanner.add_frame(f.depth);
    ms.push_back(r.time_ms);
    if (first && r.fused()) T_first = sim.state_at(f.timestamp_s).T_table_object[0], first = false;
  }
  const perception::ScanResult res = scanner.finish();
  const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Pose T_mesh_rest = T_first.inverse() * res.T_rest_model.inverse();
  std::vector<Eigen::Vector3f> in_mesh;
  for (const auto& p : res.cloud.points) in_mesh.push_back(T_mesh_rest * p);
  const perception::ScanComparison c = perception::compare_scan(in_mesh, sim.object_models()[0], 0.0005f, 0.003f, -0.5f);
  const perception::ScanComparison all = perception::compare_scan(in_mesh, sim.object_models()[0], 0.0005f, 0.003f, -1.0f);
  std::vector<double> sorted = ms;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
  const double median_ms = sorted[sorted.size() / 2];
  const double max_ms = *std::max_element(ms.begin(), ms.end());

  // The picture: scan coloured by distance to the mesh | the mesh's samples.
  {
    SurfaceSamplingConfig sc;
    sc.spacing = 0.0015f;
    const PointSet truth = sample_surface(sim.object_models()[0], sc);
    std::vector<float> dist_mm;
    for (const auto& p : in_mesh) {
      float best = 1e9f;
      for (const auto& q : truth.points) best = std::min(best, (p - q).squaredNorm());
      dist_mm.push_back(std::sqrt(best) * 1e3f);
    }
    cv::Mat img(820, 740, CV_8UC3, cv::Scalar(255, 255, 255));
    draw(img, 0, in_mesh, &dist_mm, "scan: blue 0 .. red 3 mm off");
    draw(img, 370, truth.points, nullptr, "true mesh (samples)");
    cv::imwrite((img_dir / "scan_toy_car.png").string(), img);
  }

  std::ofstream md(work / "scan.md");
  char buf[4096];
  std::snprintf(buf, sizeof buf,
                "## Scanning a tangible (§3)\n\n"
                "`flowput scan sim:scan_toy_car`: the toy car turned in eight 45° steps, then laid on each side, 4 frames per rest, "
                "Kinect v2 noise (docs/SCAN.md). The paper scans but reports no accuracy. The scan is compared with the true mesh "
                "at the scan's ground-truth pose (no fitting); the underside (normals pointing down), never seen, is left out of "
                "completeness.\n\n"
                "| measure | paper | ours | target | met |\n|---|---|---|---|---|\n"
                "| Chamfer distance (mean of the two below) | — | %.2f mm | ≤ 2 mm | %s |\n"
                "| accuracy: scan → mesh, mean (95th percentile) | — | %.2f mm (%.2f mm) | | |\n"
                "| completeness: mesh → scan, mean | — | %.2f mm | | |\n"
                "| mesh within 3 mm of the scan | — | %.1f %% (%.1f %% with the underside) | | |\n"
                "| frames fused / given (after a search) | — | %d / %d (%d) | ≥ 3 | %s |\n"
                "| points in the model (2 mm cells) | — | %zu (%d outlier cells removed) | | |\n"
                "| time a frame, median (max) | — | %.0f ms (%.0f ms) | | |\n"
                "| whole scan incl. simulation | — | %.1f s | | |\n\n"
                "![scan vs mesh](img/scan_toy_car.png)\n\n",
                c.chamfer * 1e3, c.chamfer <= 0.002f ? "yes" : "no", c.accuracy * 1e3, c.accuracy_p95 * 1e3, c.completeness * 1e3, c.coverage * 100,
                all.coverage * 100, res.views, res.frames, res.relocations, res.views >= 3 ? "yes" : "no", res.cloud.size(), res.removed_outliers,
                median_ms, max_ms, total_s);
  md << buf;
  std::fputs(buf, stdout);
  return 0;
}
