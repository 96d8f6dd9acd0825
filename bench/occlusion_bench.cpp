// §8.2's occlusion × speed study (Fig. 8): the relief map moved along the 215 cm path under a
// cardboard occluder covering a share of its top view, at several speeds; a trial succeeds when
// tracking is never lost and the pose stays within 3 mm along every axis and 5° of the truth.
// As in the paper the cardboard comes after the initial recognition: tracking starts from the
// true pose of the first frame. Writes occlusion.md and occlusion_heatmap.png to OUT_DIR.
//
// usage: occlusion_bench OUT_DIR [--full] [--shares A,B,..] [--speeds V,W,..] [--seeds N] [--verbose]
//        default: a reduced grid that runs in ~2 minutes; --full: shares 0–90 % in 10 % steps,
//        5–50 cm/s, five seeds — about half an hour. --shares (0..1), --speeds (m/s), --seeds
//        override the grid; --verbose prints every trial's worst error against the criterion;
//        --cache DIR keeps each trial's rendered scene points there and reuses them.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/depth_cloud.hpp"
#include "perception/track_eval.hpp"
#include "perception/tracker.hpp"
#include "sim/simulator.hpp"

using namespace flowput;

namespace {

struct Trial {
  bool success = false;
  float worst = 0;      // worst frame's max(translation per axis / 3 mm, rotation / 5°): < 1 passes
  int worst_frame = -1;
  float worst_mm = 0, worst_deg = 0;  // that frame's largest per-axis translation error and rotation error
  int frames = 0;
  bool lost = false;
  int lost_frame = -1;
  std::string reason;   // the tracker's reason for the last rejected frame before the loss
};

// --cache DIR: the scene points and the truth of every frame, kept per trial (rendering is most of
// a trial's time; tuning the tracker re-runs the same frames).
std::string g_cache_dir;

struct CachedFrame {
  double time_s = 0;
  Pose truth = Pose::Identity();
  std::vector<Eigen::Vector3f> scene;
};

bool read_cache(const std::filesystem::path& file, std::vector<CachedFrame>& frames) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return false;
  std::int32_t n = 0;
  in.read(reinterpret_cast<char*>(&n), sizeof n);
  frames.resize(static_cast<size_t>(std::max(0, n)));
  for (auto& f : frames) {
    std::int32_t m = 0;
    in.read(reinterpret_cast<char*>(&f.time_s), sizeof f.time_s);
    in.read(reinterpret_cast<char*>(f.truth.matrix().data()), sizeof(float) * 16);
    in.read(reinterpret_cast<char*>(&m), sizeof m);
    f.scene.resize(static_cast<size_t>(std::max(0, m)));
    in.read(reinterpret_cast<char*>(f.scene.data()), static_cast<std::streamsize>(sizeof(Eigen::Vector3f) * f.scene.size()));
  }
  return static_cast<bool>(in);
}

void write_cache(const std::filesystem::path& file, const std::vector<CachedFrame>& frames) {
  std::ofstream o(file, std::ios::binary);
  const auto n = static_cast<std::int32_t>(frames.size());
  o.write(reinterpret_cast<const char*>(&n), sizeof n);
  for (const auto& f : frames) {
    const auto m = static_cast<std::int32_t>(f.scene.size());
    o.write(reinterpret_cast<const char*>(&f.time_s), sizeof f.time_s);
    o.write(reinterpret_cast<const char*>(f.truth.matrix().data()), sizeof(float) * 16);
    o.write(reinterpret_cast<const char*>(&m), sizeof m);
    o.write(reinterpret_cast<const char*>(f.scene.data()), static_cast<std::streamsize>(sizeof(Eigen::Vector3f) * f.scene.size()));
  }
}

// One trial (one share, speed and seed).
Trial trial(float share, float speed, std::uint64_t seed) {
  sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("occlusion_path"),
                                        {"occluders[0].share=" + std::to_string(share), "objects[0].path.speed=" + std::to_string(speed),
                                         "seed=" + std::to_string(seed)});
  // The path starts after 1 s of rest; end half a second after it does.
  sc.frames = static_cast<int>(sc.fps * (1.0f + 2.15f / speed + 0.5f));
  const sim::Simulator sim(sc);
  const perception::ObjectModel model("relief", sim.object_models()[0]);
  perception::TrackerConfig cfg;
  cfg.camera_position_table = sim.T_table_camera().translation();
  std::vector<CachedFrame> frames;
  std::filesystem::path cache_file;
  if (!g_cache_dir.empty()) {
    char name[96];
    std::snprintf(name, sizeof name, "occl_%.2f_%.3f_%llu.bin", share, speed, static_cast<unsigned long long>(seed));
    cache_file = std::filesystem::path(g_cache_dir) / name;
  }
  if (cache_file.empty() || !read_cache(cache_file, frames) || static_cast<int>(frames.size()) != sc.frames) {
    const std::vector<Eigen::Vector3f> rays = pixel_rays(sim.depth_camera());
    BopFrame f;
    frames.assign(static_cast<size_t>(sc.frames), {});
    for (int i = 0; i < sc.frames; ++i) {
      sim.frame(i, f);
      CachedFrame& c = frames[static_cast<size_t>(i)];
      c.time_s = f.timestamp_s;
      c.truth = sim.T_table_camera() * f.gt[0].T_camera_object;
      for (size_t p = 0; p < rays.size(); ++p)
        if (f.depth.data[p] > 0) {
          const Eigen::Vector3f q = sim.T_table_camera() * (rays[p] * f.depth.data[p]);
          // Only the object's surroundings: nothing farther than 20 cm from it (its half-diagonal is
          // 9.4 cm, the crop margin 2 cm) can enter its box or the rays through it.
          if (q.z() > 0.0025f && (q - c.truth.translation()).head<2>().norm() < 0.2f) c.scene.push_back(q);
        }
    }
    if (!cache_file.empty()) {
      std::filesystem::create_directories(g_cache_dir);
      write_cache(cache_file, frames);
    }
  }
  std::vector<perception::GtPose> gt;
  std::vector<perception::EstimatedPose> est;
  perception::TrackState state;
  Trial t;
  t.frames = sc.frames;
  for (int i = 0; i < sc.frames; ++i) {
    const CachedFrame& c = frames[static_cast<size_t>(i)];
    const Pose& truth = c.truth;
    if (i == 0) state = perception::start_track(truth, c.time_s);
    const perception::TrackResult r = i == 0 ? perception::TrackResult{state, {}, {}, truth, 0, false, ""}
                                             : perception::track(state, c.scene, model, c.time_s, cfg);
    state = r.state;
    gt.push_back({i, "relief", truth, 1.0f});  // the occluder hides it by design: every frame counts
    if (!r.lost) est.push_back({i, "relief", 1, state.T_table_object, true});
    const Eigen::Vector3f dt = (state.T_table_object.translation() - truth.translation()).cwiseAbs();
    const float e = std::max(dt.maxCoeff() / 0.003f, rotation_distance(state.T_table_object, truth) / 0.0873f);
    if (e > t.worst) {
      t.worst = e;
      t.worst_frame = i;
      t.worst_mm = dt.maxCoeff() * 1e3f;
      t.worst_deg = rotation_distance(state.T_table_object, truth) * 57.2958f;
    }
    if (r.lost) {
      t.lost = true;
      t.lost_frame = i;
      t.reason = r.reason;
      break;
    }
  }
  const auto ev = perception::evaluate_tracking(gt, est);
  t.success = !ev.empty() && ev[0].success && ev[0].frames_counted == sc.frames;
  return t;
}

std::vector<float> parse_list(const std::string& s) {
  std::vector<float> v;
  size_t a = 0;
  while (a < s.size()) {
    size_t b = s.find(',', a);
    if (b == std::string::npos) b = s.size();
    v.push_back(std::stof(s.substr(a, b - a)));
    a = b + 1;
  }
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: occlusion_bench OUT_DIR [--full] [--shares A,B,..] [--speeds V,W,..] [--seeds N] [--verbose] [--cache DIR]\n");
    return 2;
  }
  const std::filesystem::path out = argv[1];
  bool full = false, verbose = false;
  std::vector<float> opt_shares, opt_speeds;
  int opt_seeds = 0;
  for (int a = 2; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--full") full = true;
    else if (arg == "--verbose") verbose = true;
    else if (arg == "--shares" && a + 1 < argc) opt_shares = parse_list(argv[++a]);
    else if (arg == "--speeds" && a + 1 < argc) opt_speeds = parse_list(argv[++a]);
    else if (arg == "--seeds" && a + 1 < argc) opt_seeds = std::stoi(argv[++a]);
    else if (arg == "--cache" && a + 1 < argc) g_cache_dir = argv[++a];
    else {
      std::fprintf(stderr, "occlusion_bench: unknown argument '%s'\n", arg.c_str());
      return 2;
    }
  }
  std::vector<float> shares, speeds;
  if (full) {
    for (int s = 0; s <= 9; ++s) shares.push_back(s / 10.0f);
    speeds = {0.05f, 0.10f, 0.15f, 0.20f, 0.25f, 0.35f, 0.50f};
  } else {
    shares = {0.0f, 0.3f, 0.5f, 0.6f, 0.7f, 0.8f, 0.9f};
    speeds = {0.10f, 0.25f, 0.50f};
  }
  if (!opt_shares.empty()) shares = opt_shares;
  if (!opt_speeds.empty()) speeds = opt_speeds;
  const int seeds = opt_seeds > 0 ? opt_seeds : full ? 5 : 1;
  std::vector<std::vector<float>> rate(shares.size(), std::vector<float>(speeds.size(), 0));
  for (size_t a = 0; a < shares.size(); ++a)
    for (size_t b = 0; b < speeds.size(); ++b) {
      int ok = 0;
      for (int s = 0; s < seeds; ++s) {
        const Trial t = trial(shares[a], speeds[b], 100 + static_cast<std::uint64_t>(s));
        ok += t.success ? 1 : 0;
        if (verbose)
          std::fprintf(stderr, "  share %.2f speed %.2f seed %d: %s worst %.2f of the limit at frame %d of %d (%.2f mm, %.2f°)%s%s\n", shares[a], speeds[b],
                       100 + s, t.success ? "ok  " : "FAIL", t.worst, t.worst_frame, t.frames, t.worst_mm, t.worst_deg,
                       t.lost ? (", lost at frame " + std::to_string(t.lost_frame) + ": ").c_str() : "", t.reason.c_str());
      }
      rate[a][b] = static_cast<float>(ok) / static_cast<float>(seeds);
      std::fprintf(stderr, "occlusion %2.0f %%, %2.0f cm/s: %d/%d\n", shares[a] * 100, speeds[b] * 100, ok, seeds);
    }

  std::filesystem::create_directories(out);
  std::ofstream md(out / "occlusion.md");
  md << "## Tracking under occlusion × speed (§8.2, Fig. 8)\n\n"
     << "`bench/occlusion_bench`" << (full ? " --full" : "") << ": the relief map along the 215 cm path under cardboard, "
     << seeds << (seeds == 1 ? " seed" : " seeds") << " per cell, Kinect v2 noise; success = never lost and within 3 mm per axis and 5° "
     << "on every frame (the paper's criterion). Tracking starts from the true pose (the paper occluded after the initial "
     << "recognition). Cells: share of successful trials.\n\n| occlusion |";
  for (float v : speeds) md << ' ' << static_cast<int>(v * 100 + 0.5f) << " cm/s |";
  md << "\n|---|";
  for (size_t b = 0; b < speeds.size(); ++b) md << "---:|";
  md << '\n';
  for (size_t a = 0; a < shares.size(); ++a) {
    md << "| " << static_cast<int>(shares[a] * 100 + 0.5f) << " % |";
    for (size_t b = 0; b < speeds.size(); ++b) md << ' ' << static_cast<int>(rate[a][b] * 100 + 0.5f) << " % |";
    md << '\n';
  }
  md << "\nThe paper (five participants per cell): at 10 cm/s stable up to 50 % occlusion; at 25 cm/s always lost, even "
     << "without occlusion; at 15 cm/s 100 % up to 10 % occlusion and 20 % at 20 %; at 20 cm/s 60 % without occlusion. "
     << "The issue's target: 100 % at every speed up to 25 cm/s for occlusion up to 60 %, and at least 80 % at 25 cm/s "
     << "with 80 % occlusion. Heatmap: [`img/occlusion_heatmap.png`](img/occlusion_heatmap.png).\n";

  // Heatmap: rows occlusion, columns speed, green = 100 %, red = 0 %.
  const int cw = 90, ch = 36, left = 110, top = 50;
  cv::Mat img(top + ch * static_cast<int>(shares.size()) + 50, left + cw * static_cast<int>(speeds.size()) + 20, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(img, "tracking success, relief map, 215 cm path", {10, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.55, {0, 0, 0}, 1, cv::LINE_AA);
  for (size_t a = 0; a < shares.size(); ++a) {
    cv::putText(img, std::to_string(static_cast<int>(shares[a] * 100 + 0.5f)) + " % occl.", {10, top + ch * static_cast<int>(a) + 23},
                cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
    for (size_t b = 0; b < speeds.size(); ++b) {
      const float r = rate[a][b];
      const cv::Rect cell(left + cw * static_cast<int>(b), top + ch * static_cast<int>(a), cw - 2, ch - 2);
      cv::rectangle(img, cell, cv::Scalar(80 * r + 60, 200 * r + 40, 220 * (1 - r) + 30), cv::FILLED);
      cv::putText(img, std::to_string(static_cast<int>(r * 100 + 0.5f)) + " %", {cell.x + 25, cell.y + 23}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
                  {0, 0, 0}, 1, cv::LINE_AA);
    }
  }
  for (size_t b = 0; b < speeds.size(); ++b)
    cv::putText(img, std::to_string(static_cast<int>(speeds[b] * 100 + 0.5f)) + " cm/s",
                {left + cw * static_cast<int>(b) + 15, top + ch * static_cast<int>(shares.size()) + 25}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                {0, 0, 0}, 1, cv::LINE_AA);
  cv::imwrite((out / "occlusion_heatmap.png").string(), img);
  std::fprintf(stderr, "occlusion_bench: wrote %s\n", (out / "occlusion.md").c_str());
  return 0;
}
