// Texture misalignment on a moving object, with and without latency prediction (§8.1: the Kinect
// and the projector add ≈ 155 ms). The relief map (§6.1) slides along a straight 60 cm path at
// 10, 25 and 50 cm/s (and the paper's 215 cm path with its 180° turn at 25 cm/s); the simulated
// depth camera sees it at 30 Hz and the real perception pipeline tracks it. Each frame's pose is
// what the renderer gets; the light it draws reaches the table `latency` later, when the object
// is where the simulator says. The misalignment of a texture point is the distance on the object
// between where its light lands and where it belongs (render/misalignment.hpp), over a 1 cm grid
// on the top the projector sees; per frame the median, then the median and 95th percentile over
// the frames of the move.
//
// Usage: latency_bench [--latency S] [--markdown]
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "perception/pipeline.hpp"
#include "render/misalignment.hpp"
#include "render/prediction.hpp"
#include "sim/scenario.hpp"
#include "sim/simulator.hpp"

using namespace flowput;

namespace {

struct Row {
  std::string path;
  double speed = 0;
  int frames = 0, tracked = 0;
  double none_med = 0, none_p95 = 0, pred_med = 0, pred_p95 = 0, gt_pred_med = 0;
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * v.size()))];
}

Row measure(const std::string& path_yaml, const std::string& label, double speed, double latency) {
  const std::string yaml = "frames: 1\ntable: {size: [1.6, 1.0], base: white}\nobjects:\n  - name: relief\n    model: relief_map\n    path: " +
                           path_yaml + "\n";
  sim::Scenario sc = sim::parse_scenario(yaml, "latency_bench");
  const sim::Simulator sim(sc);
  const TriangleMesh& mesh = sim.object_models()[0];
  perception::ModelDatabase db;
  db.add(perception::ObjectModel("relief", mesh));
  perception::Perception perception(db, sim.depth_camera(), sim.T_table_camera());
  const std::vector<Eigen::Vector3f> samples = render::top_surface_samples(mesh, 0.01f);
  render::PredictionConfig pc;
  pc.latency_s = latency;
  render::MotionEstimator est(pc), est_gt(pc);

  const float start = sc.objects[0].path->start;
  // The path's end from the simulator's own path object: walk state_at until it stops.
  double end = start;
  while (sim.state_at(end + 0.05).object_moving[0] || end < start + 0.1) end += 0.05;
  const double fps = sc.fps;
  const int n = static_cast<int>((end + 0.3) * fps);
  Row row;
  row.path = label;
  row.speed = speed;
  std::vector<double> none, pred, gt_pred;
  BopFrame f;
  for (int i = 0; i < n; ++i) {
    sim.frame(i, f);
    const double t = f.timestamp_s;
    const perception::FrameResult r = perception.process(f.depth, t);
    const Pose T_gt = sim.state_at(t).T_table_object[0];
    est_gt.add(T_gt, t);
    const perception::TrackedObject* obj = nullptr;
    for (const auto& o : r.objects)
      if (o.status != perception::TrackStatus::lost) obj = &o;
    if (obj) est.add(obj->T_table_object, t);
    // Judge the frames whose pose and display time both fall in the move, after 0.3 s of it
    // (the velocity fit's window and the tracker's start).
    if (t < start + 0.3 || t + latency > end) continue;
    ++row.frames;
    if (!obj) continue;
    ++row.tracked;
    const Pose T_true = sim.state_at(t + latency).T_table_object[0];
    const Pose& P = sim.T_table_projector();
    none.push_back(render::texture_misalignment(mesh, samples, obj->T_table_object, T_true, P).median_m);
    pred.push_back(render::texture_misalignment(mesh, samples, est.predict(t + latency), T_true, P).median_m);
    gt_pred.push_back(render::texture_misalignment(mesh, samples, est_gt.predict(t + latency), T_true, P).median_m);
  }
  row.none_med = percentile(none, 0.5), row.none_p95 = percentile(none, 0.95);
  row.pred_med = percentile(pred, 0.5), row.pred_p95 = percentile(pred, 0.95);
  row.gt_pred_med = percentile(gt_pred, 0.5);
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  double latency = 0.155;
  bool markdown = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--latency") && i + 1 < argc) latency = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--markdown")) markdown = true;
    else {
      std::fprintf(stderr, "usage: latency_bench [--latency S] [--markdown]\n");
      return 2;
    }
  }
  std::vector<Row> rows;
  for (double v : {0.10, 0.25, 0.50}) {
    const std::string p = "{waypoints: [[-0.30, 0.0], [0.30, 0.0]], speed: " + std::to_string(v) + ", start: 0.5}";
    rows.push_back(measure(p, "straight 60 cm", v, latency));
  }
  rows.push_back(measure("{preset: paper_215cm, speed: 0.25, start: 0.5}", "§8.2's 215 cm (180° turn)", 0.25, latency));
  if (markdown) {
    std::printf("| path | speed | frames (tracked) | without prediction: median / p95 | with prediction: median / p95 | target | met | prediction from true poses |\n");
    std::printf("|---|---|---|---|---|---|---|---|\n");
  }
  for (const Row& r : rows) {
    const bool has_target = r.speed == 0.25 && r.path.rfind("straight", 0) == 0;
    if (markdown)
      std::printf("| %s | %.0f cm/s | %d (%d) | %.1f / %.1f mm | %.1f / %.1f mm | %s | %s | %.2f mm |\n", r.path.c_str(), r.speed * 100, r.frames,
                  r.tracked, r.none_med * 1e3, r.none_p95 * 1e3, r.pred_med * 1e3, r.pred_p95 * 1e3, has_target ? "≤ 3 mm" : "–",
                  has_target ? (r.pred_med <= 0.003 ? "yes" : "no") : "–", r.gt_pred_med * 1e3);
    else
      std::printf("%-28s %4.0f cm/s  frames %3d tracked %3d  none %.2f/%.2f mm  predicted %.2f/%.2f mm  (true poses predicted %.2f mm)\n",
                  r.path.c_str(), r.speed * 100, r.frames, r.tracked, r.none_med * 1e3, r.none_p95 * 1e3, r.pred_med * 1e3, r.pred_p95 * 1e3,
                  r.gt_pred_med * 1e3);
  }
  return 0;
}
