// Plane removal and clustering (§4.1.2-4.1.3) on the seven labelled mOSD scenes (Kinect v1/Xtion,
// shared/data/mosd), scored per object against the labels: for each labelled object (labels
// 20-29 object 1, 30-39 object 2, ...: label / 10), the cluster holding most of its points;
// recall = its share of the object's points, precision = the object's share of that cluster.
// Objects are scored on their points above the height threshold (what preprocessing can keep at
// all) and on all their points. Two configurations: the paper's defaults (tuned for a Kinect v2
// at 0.95 m) and the thresholds derived from the Kinect v1 noise model σ_z = 1.2 mm + 1.9 mm
// (z/m - 0.4)² at the scene's median depth (perception/sensor_scale.hpp).
//
// usage: mosd_bench [OUT.md]   (Markdown to OUT.md, or stdout)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "io/pcd_io.hpp"
#include "perception/cloud_frame.hpp"
#include "perception/preprocess.hpp"
#include "perception/sensor_scale.hpp"
#include "perception/table_plane.hpp"

using namespace flowput;
using namespace flowput::perception;

namespace {

struct Score {
  double precision = 0, recall = 0, recall_all = 0;
  double table_share = 0;  // table points (labels 1-9, or unlabelled) in the objects' best clusters
  double merged = 0;       // objects whose best cluster is also another object's best cluster
  int objects = 0, clusters = 0;
  double ms = 0;
  int isolated_removed = 0;
};

Score score(const PointSet& cloud, const CloudFrame& frame, const Pose& T_table_camera, const PreprocessConfig& cfg) {
  Score s;
  std::vector<double> ms;
  PreprocessResult r;
  // The work buffers are kept from run to run, as a pipeline keeps them from frame to frame: the
  // overload without them allocates ≈ 20 MB a call at 640 × 480, and the page faults of that cost
  // 30-50 ms on this (virtual) machine, four times the computation (preprocess.hpp).
  PreprocessScratch scratch;
  for (int k = 0; k < 5; ++k) {  // median of five runs
    const auto t0 = std::chrono::steady_clock::now();
    r = preprocess(frame.depth, frame.rays, T_table_camera, cfg, scratch);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  s.ms = ms[2];
  s.isolated_removed = r.removed_isolated;
  std::map<int, std::map<int, int>> by_object;  // object → cluster → points (above the threshold)
  std::map<int, int> object_all;                // object → all its valid points
  std::map<int, int> cluster_size, cluster_table;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const int l = static_cast<int>(cloud.labels[i]);
    const int c = r.labels.data[i];
    if (c >= 0) ++cluster_size[c];
    if (c >= 0 && l < 20) ++cluster_table[c];
    if (l < 20 || !(frame.depth.data[i] > 0)) continue;
    ++object_all[l / 10];
    if (r.height.data[i] > cfg.height_threshold) ++by_object[l / 10][c];
  }
  std::map<int, int> best_of;  // object → its best cluster
  std::map<int, int> claimed;  // cluster → objects taking it as their best
  for (const auto& [o, m] : by_object) {
    int best = 0, best_c = -1;
    for (const auto& [c, k] : m)
      if (c >= 0 && k > best) best = k, best_c = c;
    best_of[o] = best_c;
    if (best_c >= 0 && object_all[o] >= 100) ++claimed[best_c];
  }
  for (const auto& [o, m] : by_object) {
    int total = 0, best = 0, best_c = -1;
    for (const auto& [c, k] : m) {
      total += k;
      if (c >= 0 && k > best) best = k, best_c = c;
    }
    if (object_all[o] < 100) continue;  // slivers
    ++s.objects;
    s.recall += total ? static_cast<double>(best) / total : 0;
    s.recall_all += static_cast<double>(best) / object_all[o];
    s.precision += best_c >= 0 ? static_cast<double>(best) / cluster_size[best_c] : 0;
    s.table_share += best_c >= 0 ? static_cast<double>(cluster_table[best_c]) / cluster_size[best_c] : 0;
    s.merged += best_c >= 0 && claimed[best_c] > 1;
  }
  s.clusters = static_cast<int>(r.clusters.size());
  if (s.objects) s.precision /= s.objects, s.recall /= s.objects, s.recall_all /= s.objects, s.table_share /= s.objects;
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  const std::filesystem::path dir = std::filesystem::path(FLOWPUT_SHARED_DATA_DIR) / "mosd";
  if (!std::filesystem::exists(dir)) {
    std::fprintf(stderr, "mosd_bench: %s absent (shared/data is absent)\n", dir.c_str());
    return 2;
  }
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".pcd") files.push_back(e.path());
  std::sort(files.begin(), files.end(), [](const auto& a, const auto& b) {
    return std::stoi(a.stem().string().substr(4)) < std::stoi(b.stem().string().substr(4));
  });
  std::ostringstream md;
  md << "| scene | objects | median depth | σ_z (model) | plane RMS | defaults: P / R (R all) | table in cluster | merged | clusters | isolated dropped | "
        "noise-scaled: P / R (R all) | table in cluster | merged | clusters | isolated dropped | ms (default / scaled) |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  Score sum_d, sum_s;
  std::string thresholds;
  int n = 0;
  char buf[512];
  for (const auto& f : files) {
    const PointSet cloud = load_pcd(f.string());
    const CloudFrame frame = frame_from_cloud(cloud);
    const TablePlaneFit plane = fit_table_plane(valid_points(frame));
    if (!plane.ok) {
      md << "| " << f.stem().string() << " | no table plane: " << plane.reason << " |\n";
      continue;
    }
    const Pose T_table_camera = plane.T_camera_table.inverse();
    SensorScale sc;
    sc.depth_m = frame.median_depth;
    sc.pixel_m = frame.pixel_at_median_depth;
    sc.noise_sigma_m = kinect_v1_sigma(frame.median_depth);
    const PreprocessConfig def, scaled = scaled_preprocess_config(sc);
    const Score d = score(cloud, frame, T_table_camera, def), s = score(cloud, frame, T_table_camera, scaled);
    std::snprintf(buf, sizeof buf,
                  "| %s | %d | %.2f m | %.1f mm | %.1f mm | %.0f %% / %.0f %% (%.0f %%) | %.0f %% | %g | %d | %d | %.0f %% / %.0f %% (%.0f %%) | %.0f %% | %g | %d | %d | %.1f / %.1f |\n",
                  f.stem().c_str(), d.objects, frame.median_depth, sc.noise_sigma_m * 1e3, plane.rms * 1e3, 100 * d.precision, 100 * d.recall,
                  100 * d.recall_all, 100 * d.table_share, d.merged, d.clusters, d.isolated_removed, 100 * s.precision, 100 * s.recall,
                  100 * s.recall_all, 100 * s.table_share, s.merged, s.clusters, s.isolated_removed, d.ms, s.ms);
    md << buf;
    auto add = [](Score& a, const Score& b) {
      a.precision += b.precision, a.recall += b.recall, a.recall_all += b.recall_all, a.objects += b.objects, a.ms += b.ms,
      a.table_share += b.table_share, a.merged += b.merged;
    };
    add(sum_d, d), add(sum_s, s);
    ++n;
    if (f == files.front()) {
      std::snprintf(buf, sizeof buf, "%.2f m: height threshold %.1f mm, neighbours within %.1f mm, connect %.1f mm, cluster gap %.1f mm, min %d px",
                    frame.median_depth, scaled.height_threshold * 1e3, scaled.neighbour_radius * 1e3, scaled.connect_distance * 1e3,
                    scaled.cluster_tolerance * 1e3, scaled.min_cluster_points);
      std::fprintf(stderr, "scaled thresholds at %s\n", buf);
      thresholds = buf;
    }
  }
  if (n) {
    std::snprintf(buf, sizeof buf, "| **mean** | %d | | | | %.0f %% / %.0f %% (%.0f %%) | %.0f %% | %g | | | %.0f %% / %.0f %% (%.0f %%) | %.0f %% | %g | | | %.1f / %.1f |\n",
                  sum_d.objects, 100 * sum_d.precision / n, 100 * sum_d.recall / n, 100 * sum_d.recall_all / n, 100 * sum_d.table_share / n,
                  sum_d.merged, 100 * sum_s.precision / n, 100 * sum_s.recall / n, 100 * sum_s.recall_all / n, 100 * sum_s.table_share / n,
                  sum_s.merged, sum_d.ms / n, sum_s.ms / n);
    md << buf;
  }
  md << "\nNoise-scaled thresholds for " << files.front().stem().string() << " at " << thresholds << ".\n";
  if (argc > 1) {
    std::ofstream(argv[1]) << md.str();
  } else {
    std::fputs(md.str().c_str(), stdout);
  }
  return n ? 0 : 1;
}
