// Calibration accuracy in the simulator over several seeds (median and worst), and its time:
// the two calib_boxes views, the full Gray-code sequence each, against the simulator's true
// projector. Writes WORK_DIR/calibration.md (a Markdown section) and
// WORK_DIR/calibration_residuals.png (the residual picture of the first seed).
// usage: calibration_bench WORK_DIR [SEEDS]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "calibration/calibrate.hpp"
#include "calibration/residual_plot.hpp"
#include "calibration/sim_capture.hpp"
#include "sim/scenario.hpp"

using namespace flowput;
using namespace flowput::calibration;

namespace {
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}
double worst(const std::vector<double>& v) { return v.empty() ? 0 : *std::max_element(v.begin(), v.end()); }
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: calibration_bench WORK_DIR [SEEDS]\n");
    return 1;
  }
  const std::filesystem::path work = argv[1];
  const int seeds = argc > 2 ? std::atoi(argv[2]) : 5;
  using clock = std::chrono::steady_clock;
  std::vector<double> med, p95, dt, dr, dfx, t_capture, t_decode, t_solve;
  const auto patterns = gray_code_sequence(1280, 800);
  for (int s = 1; s <= seeds; ++s) {
    std::vector<PatternCapture> views;
    sim::Simulator* first = nullptr;
    std::vector<std::unique_ptr<sim::Simulator>> sims;
    const auto t0 = clock::now();
    for (const char* name : {"calib_boxes", "calib_boxes_2"}) {
      sims.push_back(std::make_unique<sim::Simulator>(sim::load_scenario(sim::resolve_scenario(name), {"seed=" + std::to_string(s)})));
      views.push_back(capture_sim(*sims.back(), patterns));
    }
    first = sims[0].get();
    t_capture.push_back(std::chrono::duration<double>(clock::now() - t0).count());
    const CalibrationResult r = calibrate(views, first->T_table_camera());
    if (!r.ok) {
      std::fprintf(stderr, "seed %d: calibration failed\n", s);
      return 1;
    }
    med.push_back(r.median_px);
    p95.push_back(r.p95_px);
    dt.push_back(1000 * translation_distance(r.calibration.T_table_projector, first->T_table_projector()));
    dr.push_back(rotation_distance(r.calibration.T_table_projector, first->T_table_projector()) * 180 / M_PI);
    dfx.push_back(std::abs(r.calibration.projector.fx - first->projector_camera().fx));
    t_decode.push_back(r.seconds_decode);
    t_solve.push_back(r.seconds_solve);
    std::fprintf(stderr, "seed %d: median %.3f px, p95 %.3f px, pose %.2f mm %.3f deg, |dfx| %.2f px, %zu points\n", s, med.back(),
                 p95.back(), dt.back(), dr.back(), dfx.back(), r.correspondences.size());
    if (s == 1) write_residual_plot(work / "calibration_residuals.png", r);
  }
  auto met = [](bool b) { return b ? "met" : "**not met**"; };
  std::ofstream md(work / "calibration.md");
  char buf[512];
  md << "## Camera-projector calibration (simulator)\n\n";
  std::snprintf(buf, sizeof buf,
                "Gray codes (44 frames a view) in the simulated colour camera, two views (`calib_boxes`, `calib_boxes_2`: "
                "boxes 10-30 cm high and two ramps), %d seeds (a seed changes the depth and colour noise; scene and "
                "projector stay); against the simulator's true 1280x800 projector. No figure of the paper to compare "
                "with.\n\n",
                seeds);
  md << buf;
  md << "| | median | worst | target | |\n|---|---|---|---|---|\n";
  std::snprintf(buf, sizeof buf, "| reprojection error, median (px) | %.3f | %.3f | ≤ 0.5 | %s |\n", median(med), worst(med), met(worst(med) <= 0.5));
  md << buf;
  std::snprintf(buf, sizeof buf, "| reprojection error, p95 (px) | %.3f | %.3f | | |\n", median(p95), worst(p95));
  md << buf;
  std::snprintf(buf, sizeof buf, "| projector position error (mm) | %.2f | %.2f | ≤ 2 | %s |\n", median(dt), worst(dt), met(worst(dt) <= 2));
  md << buf;
  std::snprintf(buf, sizeof buf, "| projector rotation error (°) | %.3f | %.3f | ≤ 0.2 | %s |\n", median(dr), worst(dr), met(worst(dr) <= 0.2));
  md << buf;
  std::snprintf(buf, sizeof buf, "| focal length error (px of 2567) | %.2f | %.2f | | |\n", median(dfx), worst(dfx));
  md << buf;
  std::snprintf(buf, sizeof buf, "| time: simulate 2 × 44 frames (s) | %.2f | %.2f | | |\n", median(t_capture), worst(t_capture));
  md << buf;
  std::snprintf(buf, sizeof buf, "| time: decode + correspondences, 2 views (s) | %.2f | %.2f | | |\n", median(t_decode), worst(t_decode));
  md << buf;
  std::snprintf(buf, sizeof buf, "| time: solve (DLT + robust LM) (s) | %.2f | %.2f | | |\n\n", median(t_solve), worst(t_solve));
  md << buf;
  md << "Wall-clock times on a shared 2-core machine (noisy; the simulation dominates, calibration proper is decode + "
        "solve). Residuals of seed 1 over the projector image: `calibration_residuals.png`.\n";
  return 0;
}
