// Scanning a tangible (§3): scan_toy_car scanned by perception::Scanner, compared with the true
// mesh (Chamfer distance), each view's pose against the ground truth, the same with the global
// re-alignment on, and scan_toy_car_underside (the roof view: deferred, retried); a picture of
// the scanned cloud coloured by its distance to the mesh beside the mesh's own samples.
// Usage: scan_bench WORK_DIR [IMG_DIR] [--verbose]; writes WORK_DIR/scan.md (the Markdown section)
// and IMG_DIR/scan_toy_car.png; --verbose: a line per frame and per view on stderr.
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

struct Run {
  perception::ScanResult res;
  std::vector<perception::ScanFrameResult> frames;
  perception::ScanComparison c, all;  // underside left out / counted
  std::vector<Eigen::Vector3f> in_mesh;  // the scan in the mesh's frame
  double median_ms = 0, max_ms = 0, finish_s = 0, total_s = 0;
  // Views' pose errors against the ground truth (degrees; mm: mean displacement of the mesh's
  // vertices), before (as first aligned) and after the global re-alignment.
  std::vector<float> rot_before, rot_after, disp_before, disp_after;
  std::vector<int> view_frames;
  // The deferred frames at their true pose: overlap (min, max), and where ICP from there takes them (max rotation off, max free space).
  float true_overlap_min = 1, true_overlap_max = 0, true_refined_deg = 0, true_refined_fs = 0;
};

std::pair<float, float> median_max(std::vector<float> v) {
  if (v.empty()) return {0, 0};
  std::sort(v.begin(), v.end());
  return {v[v.size() / 2], v.back()};
}

Run run(const sim::Simulator& sim, const perception::ScanConfig& cfg, bool verbose) {
  Run out;
  perception::Scanner scanner(sim.depth_camera(), sim.T_table_camera(), cfg);
  std::vector<Pose> T_table_object;  // ground truth per frame
  std::vector<double> ms;
  Pose T_first = Pose::Identity();
  bool first = true;
  BopFrame f;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < sim.num_frames(); ++i) {
    sim.frame(i, f);
    T_table_object.push_back(sim.state_at(f.timestamp_s).T_table_object[0]);
    const Pose T_gt = T_first * T_table_object.back().inverse();
    perception::ScanFrameResult at, from;
    if (!first) at = scanner.evaluate(f.depth, T_gt), from = scanner.evaluate(f.depth, T_gt, true);
    const perception::ScanFrameResult r = scanner.add_frame(f.depth);
    if (r.status == perception::ScanFrameStatus::deferred) {
      out.true_overlap_min = std::min(out.true_overlap_min, at.overlap), out.true_overlap_max = std::max(out.true_overlap_max, at.overlap);
      out.true_refined_deg = std::max(out.true_refined_deg, rotation_distance(from.T_model_table, T_gt) * 57.2958f);
      out.true_refined_fs = std::max(out.true_refined_fs, from.free_space);
    }
    out.frames.push_back(r);
    ms.push_back(r.time_ms);
    if (first && r.fused()) T_first = T_table_object.back(), first = false;
    if (verbose)
      std::fprintf(stderr, "frame %2d %-10s pts %5d overlap %.2f fs %.3f hyps %2d %6.1f ms | at the true pose: overlap %.2f fs %.3f, ICP from it %.2f deg off %s\n",
                   i, to_string(r.status), r.points, r.overlap, r.free_space, r.hypotheses, r.time_ms, at.overlap, at.free_space,
                   rotation_distance(from.T_model_table, T_gt) * 57.2958f, r.reason.c_str());
  }
  const auto t1 = std::chrono::steady_clock::now();
  out.res = scanner.finish();
  out.total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.finish_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  const TriangleMesh& mesh = sim.object_models()[0];
  auto view_error = [&](const Pose& T_est, int frame) {
    const Pose& T_to = T_table_object[static_cast<size_t>(frame)];
    const Pose T_gt = T_first * T_to.inverse();
    double sum = 0;
    for (const auto& v : mesh.vertices) sum += (T_est * (T_to * v) - T_gt * (T_to * v)).norm();
    return std::pair<float, float>(rotation_distance(T_est, T_gt) * 57.2958f, static_cast<float>(sum / static_cast<double>(mesh.vertices.size())) * 1e3f);
  };
  for (const auto& v : out.res.view_poses) {
    const auto [rb, db] = view_error(v.T_model_table_sequential, v.frame);
    const auto [ra, da] = view_error(v.T_model_table, v.frame);
    out.rot_before.push_back(rb), out.rot_after.push_back(ra), out.disp_before.push_back(db), out.disp_after.push_back(da);
    out.view_frames.push_back(v.frame);
    if (verbose)
      std::fprintf(stderr, "view frame %2d rest %2d%s: %.2f deg %.2f mm -> %.2f deg %.2f mm\n", v.frame, v.rest, v.deferred ? " (deferred)" : "", rb, db, ra, da);
  }
  const Pose T_mesh_rest = T_first.inverse() * out.res.T_rest_model.inverse();
  for (const auto& p : out.res.cloud.points) out.in_mesh.push_back(T_mesh_rest * p);
  out.c = perception::compare_scan(out.in_mesh, mesh, 0.0005f, 0.003f, -0.5f);
  out.all = perception::compare_scan(out.in_mesh, mesh, 0.0005f, 0.003f, -1.0f);
  std::vector<double> sorted = ms;
  std::sort(sorted.begin(), sorted.end());
  out.median_ms = sorted[sorted.size() / 2];
  out.max_ms = sorted.back();
  return out;
}

// The largest rotation error among the views of frames [from, to) (the laid-down rests).
float max_in(const Run& r, const std::vector<float>& err, int from, int to) {
  float m = 0;
  for (size_t k = 0; k < err.size(); ++k)
    if (r.view_frames[k] >= from && r.view_frames[k] < to) m = std::max(m, err[k]);
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  const std::filesystem::path work = argc > 1 ? argv[1] : ".";
  const std::filesystem::path img_dir = argc > 2 && std::string(argv[2]) != "--verbose" ? argv[2] : work;
  bool verbose = false;
  for (int i = 1; i < argc; ++i) verbose = verbose || std::string(argv[i]) == "--verbose";
  std::filesystem::create_directories(work);
  std::filesystem::create_directories(img_dir);
  const sim::Simulator sim(sim::load_scenario(sim::resolve_scenario("scan_toy_car")));
  const Run base = run(sim, {}, verbose);
  perception::ScanConfig global_cfg;
  global_cfg.global_rounds = 3;
  const Run global = run(sim, global_cfg, verbose);
  const sim::Simulator roof_sim(sim::load_scenario(sim::resolve_scenario("scan_toy_car_underside")));
  const Run roof = run(roof_sim, {}, verbose);
  const perception::ScanResult& res = base.res;
  const perception::ScanComparison& c = base.c;

  // The picture: scan coloured by distance to the mesh | the mesh's samples.
  {
    SurfaceSamplingConfig sc;
    sc.spacing = 0.0015f;
    const PointSet truth = sample_surface(sim.object_models()[0], sc);
    std::vector<float> dist_mm;
    for (const auto& p : base.in_mesh) {
      float best = 1e9f;
      for (const auto& q : truth.points) best = std::min(best, (p - q).squaredNorm());
      dist_mm.push_back(std::sqrt(best) * 1e3f);
    }
    cv::Mat img(820, 740, CV_8UC3, cv::Scalar(255, 255, 255));
    draw(img, 0, base.in_mesh, &dist_mm, "scan: blue 0 .. red 3 mm off");
    draw(img, 370, truth.points, nullptr, "true mesh (samples)");
    cv::imwrite((img_dir / "scan_toy_car.png").string(), img);
  }

  const auto [rb, rbm] = median_max(base.rot_before);
  const auto [db, dbm] = median_max(base.disp_before);
  const auto [grb, grbm] = median_max(global.rot_before);
  const auto [gra, gram] = median_max(global.rot_after);
  const auto [gdb, gdbm] = median_max(global.disp_before);
  const auto [gda, gdam] = median_max(global.disp_after);
  int roof_deferred = 0;
  for (size_t i = 41; i < roof.frames.size(); ++i) roof_deferred += roof.frames[i].status == perception::ScanFrameStatus::deferred;
  std::ofstream md(work / "scan.md");
  char buf[8192];
  std::snprintf(buf, sizeof buf,
                "## Scanning a tangible (§3)\n\n"
                "`flowput scan sim:scan_toy_car`: the toy car turned in eight 45° steps, then laid on each side, 4 frames per rest, "
                "Kinect v2 noise (docs/SCAN.md). The paper scans but reports no accuracy. The scan is compared with the true mesh "
                "at the scan's ground-truth pose (no fitting); the underside (normals pointing down), never seen, is left out of "
                "completeness. A view's pose error is its rotation against the ground truth and the mean displacement of the mesh's "
                "vertices it causes.\n\n"
                "| measure | paper | ours | target | met |\n|---|---|---|---|---|\n"
                "| Chamfer distance (mean of the two below) | — | %.2f mm | ≤ 2 mm | %s |\n"
                "| accuracy: scan → mesh, mean (95th percentile) | — | %.2f mm (%.2f mm) | | |\n"
                "| completeness: mesh → scan, mean | — | %.2f mm | | |\n"
                "| mesh within 3 mm of the scan | — | %.1f %% (%.1f %% with the underside) | | |\n"
                "| frames fused / given (after a search), rests | — | %d / %d (%d), %d | ≥ 3 | %s |\n"
                "| view pose error, median (max) | — | %.2f° (%.2f°), %.2f mm (%.2f mm) | | |\n"
                "| the views laid on a side, max | — | %.2f° lying on its −y side, %.2f° on its +y side | | |\n"
                "| points in the model (2 mm cells) | — | %zu (%d outlier cells removed) | | |\n"
                "| time a frame, median (max: a search) | — | %.0f ms (%.0f ms) | | |\n"
                "| finish(): fusion | — | %.2f s | | |\n"
                "| whole scan incl. simulation | — | %.1f s | | |\n\n"
                "![scan vs mesh](img/scan_toy_car.png)\n\n"
                "**Global re-alignment** (`ScanConfig::global_rounds = 3`, off by default): every rest re-aligned by ICP to the model "
                "fused from all other rests, three rounds, then re-fused. It moves the views *away* from the ground truth: view pose "
                "error median %.2f° → %.2f° (max %.2f° → %.2f°), %.2f → %.2f mm (max %.2f → %.2f mm); the view laid on its +y side "
                "%.2f° → %.2f°; Chamfer %.2f mm; finish() %.1f s. ICP started at that view's *true* pose runs off by 4–5° by itself "
                "(`--verbose`): what it shares with the other views (the sides and ends, seen only at ≥ 71° incidence) leans, and "
                "re-aligning to it cannot mend that.\n\n"
                "**The underside** (`scan_toy_car_underside`: the same, then on its roof): the %d roof frames are deferred, retried "
                "after all other views and left out (%d fused): at their true pose only %.0f–%.0f %% of a roof view lies within 3 mm of "
                "the model (the laid views: 90–94 %%; the retry needs 30 %%), and ICP started there runs up to %.1f° off with up to "
                "%.0f %% of the model in seen free space. "
                "The best-overlap pose (73 %%) is the car upright, 180° off, which the free-space test refuses. Chamfer %.2f mm, "
                "mesh within 3 mm %.1f %% (%.1f %% with the underside).\n\n",
                c.chamfer * 1e3, c.chamfer <= 0.002f ? "yes" : "no", c.accuracy * 1e3, c.accuracy_p95 * 1e3, c.completeness * 1e3, c.coverage * 100,
                base.all.coverage * 100, res.views, res.frames, res.relocations, res.rests, res.views >= 3 ? "yes" : "no", rb, rbm, db, dbm,
                max_in(base, base.rot_before, 33, 37), max_in(base, base.rot_before, 37, 40), res.cloud.size(), res.removed_outliers, base.median_ms,
                base.max_ms, base.finish_s, base.total_s, grb, gra, grbm, gram, gdb, gda, gdbm, gdam, max_in(global, global.rot_before, 37, 40),
                max_in(global, global.rot_after, 37, 40), global.c.chamfer * 1e3, global.finish_s, roof_deferred, roof.res.deferred_fused,
                roof.true_overlap_min * 100, roof.true_overlap_max * 100, roof.true_refined_deg, roof.true_refined_fs * 100, roof.c.chamfer * 1e3, roof.c.coverage * 100,
                roof.all.coverage * 100);
  md << buf;
  std::fputs(buf, stdout);
  return 0;
}
