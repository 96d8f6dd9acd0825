// Issue 3, numbers 4 and 5: the smallest box and blob that are still recognised and tracked
// (§9.1: 5 × 5 × 2 cm; target 3 × 3 × 1.5 cm), and recognition over many random placements of
// every shipped tangible among distractors (target: no false recognitions). Runs the whole
// per-frame pipeline (perception::Perception: preprocess, track, recognise) on simulated Kinect v2
// frames (camera 95 cm above the table, the simulator's default noise) and scores it against the
// simulator's ground truth. Prints Markdown on stdout.
//
// usage: recognition_sweep_bench size|placements|probe|probe-yaw [--trials N] [--only LABEL] [--verbose]
//        placements also [--min-coverage C] [--min-width-ratio R] [--max-mean-distance M] (RecognitionConfig overrides)
//        size also [--frames] (every frame's signed error, confidence and moving flag on stderr; implies --verbose)
//        size and placements: [--small-object-size S] (metres: TrackerConfig's point-to-point stage below it; 0 off)
//                             [--no-yaw-rate-observability] (TrackerConfig::yaw_rate_observability off: the yaw rate learns with the full velocity_gain)
//                             [--confirm-frames K] (PipelineConfig::confirm_frames: a weakly seen yaw is fitted over K frames
//                             before the first report; 1 = off: reported at the first frame's yaw) [--confirm-yaw-sigma DEG]
//        (--only: the size shapes whose label contains LABEL, e.g. "3 × 3 × 1.5")
//        size and placements: [--table fitted|true] (default fitted: the table found by fit_table_plane on the first
//                             frame, nothing of the truth handed in; true: the simulator's table pose, the oracle)
//                             [--noise PRESET] (camera.noise.preset) [--set KEY=VALUE] (any scenario override)
//
//   size:       boxes 2–5 cm side × 1–2 cm high and blobs 2–5 cm (half as high), N trials each
//               (random position, yaw and direction, seed per trial); each trial rests 5 frames,
//               then slides 5 cm at 10 cm/s. Recognised: the right model reported; frames to
//               recognition from the first frame; tracked: from recognition on, never lost and
//               every frame within 3 mm along each axis and 5° (modulo the shape's rotational
//               symmetry: a quarter turn for a square box, a half turn for a rectangular one).
//   probe-yaw:  the 3 and 5 cm box and blob at N still places: how far a turn moves the shape's
//               visible surface, the points' yaw information and σ from one frame, where the
//               tracker's last ICP stage ends from the true pose turned by ±4–12°, and the mean
//               and spread of its yaw over 8 frames (bias against noise).
//   placements: N trials, each with four tangibles (every shipped one in turn) and three
//               distractors (mug, keyboard, pen, unknown boxes) at random non-overlapping places
//               and yaws, documents on the table; 20 still frames each.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <numbers>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

#include "core/angles.hpp"
#include "io/mesh_io.hpp"
#include "core/depth_cloud.hpp"
#include "perception/pipeline.hpp"
#include "perception/preprocess.hpp"
#include "perception/table_plane.hpp"
#include "sim/scenario.hpp"
#include "sim/shapes.hpp"
#include "sim/simulator.hpp"

using namespace flowput;
using namespace flowput::perception;

namespace {


// A blob (sim::blob's shape) scaled to the bounding box sx × sy × sz.
TriangleMesh sized_blob(float sx, float sy, float sz, std::uint64_t seed) {
  TriangleMesh m = sim::blob(1.0f, seed);
  const Eigen::Vector3f size = m.bounds().size();
  const Eigen::Vector3f s(sx / size.x(), sy / size.y(), sz / size.z());
  for (auto& v : m.vertices) v = v.cwiseProduct(s);  // base stays on z = 0, centred in x and y
  return sim::subdivide_long_edges(m, 0.01f);
}

// Rotation error (radians) of `est` against `truth`, modulo `order`-fold symmetry about the
// object's z axis (1: none, 0: any yaw, only the tilt counts).
float rotation_error(const Pose& est, const Pose& truth, int order) {
  const Eigen::Matrix3f R = truth.linear().transpose() * est.linear();
  if (order == 0) return std::acos(std::clamp(R(2, 2), -1.0f, 1.0f));
  float best = kPi;
  for (int k = 0; k < order; ++k) {
    const Eigen::Matrix3f S = Eigen::AngleAxisf(2 * kPi * static_cast<float>(k) / static_cast<float>(order), Eigen::Vector3f::UnitZ()).toRotationMatrix();
    best = std::min(best, Eigen::AngleAxisf(R * S.transpose()).angle());
  }
  return best;
}

float axis_error(const Pose& est, const Pose& truth) { return (est.translation() - truth.translation()).cwiseAbs().maxCoeff(); }

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// What the pipeline is handed (size and placements). By default nothing of the ground truth: the
// table is fitted on the first frame (fit_table_plane, as `flowput serve` does with a live
// camera) and the truth is taken into that fitted table's frame for scoring; --table true hands
// in the simulator's table pose instead (the oracle variant). --noise and --set: scenario overrides.
bool g_true_table = false;
std::vector<std::string> g_overrides;

struct PipelineTable {
  Pose T_table_camera = Pose::Identity();  // handed to Perception
  Pose T_fit_sim = Pose::Identity();       // the simulator's table frame → that one
};

PipelineTable pipeline_table(const sim::Simulator& sim, const BopFrame& first) {
  PipelineTable t;
  if (g_true_table) {
    t.T_table_camera = sim.T_table_camera();
    return t;
  }
  const TablePlaneFit fit = fit_table_plane(depth_to_points(first.depth, first.camera));
  if (!fit.ok) throw std::runtime_error("recognition_sweep_bench: no table in the first frame: " + fit.reason);
  t.T_table_camera = fit.T_camera_table.inverse();
  t.T_fit_sim = t.T_table_camera * sim.T_table_camera().inverse();
  return t;
}

std::string handed_in() {
  return g_true_table ? "Handed in: the simulator's table pose (oracle variant, `--table true`), the camera's intrinsics and the database; "
                        "not handed in: any object's pose or place. "
                      : "Handed in: the camera's intrinsics and the database. Not handed in: the table (fitted by `fit_table_plane` on "
                        "the first frame, as `flowput serve` does; the truth is taken into its frame for scoring), any object's pose or "
                        "place (recognition from scratch on the whole frame). ";
}

struct TempDir {
  std::filesystem::path path = std::filesystem::temp_directory_path() / ("flowput_recognition_sweep_" + std::to_string(::getpid()));
  TempDir() { std::filesystem::create_directories(path); }
  ~TempDir() { std::filesystem::remove_all(path); }
};

// ---- minimum size ----

struct SizeShape {
  std::string label;  // "box 3 × 3 × 1.5"
  bool is_box = true;
  float side = 0, height = 0;  // metres
  int symmetry = 4;
  std::string file;
};

struct SizeTrial {
  bool recognised = false, tracked = false;
  int latency = -1;
  float worst_axis = 0, worst_rot = 0;  // over the tracked frames
  float first_axis = 0, first_rot = 0;  // at recognition
  float rest_rot = 0, slide_rot = 0;    // worst while resting / sliding
  std::string note;
};

// Signed yaw error (radians) of `est` against `truth` about the table's z axis, reduced modulo
// `order`-fold symmetry to (−π / order, π / order] (order ≤ 1: to (−π, π]).
float signed_yaw_error(const Pose& est, const Pose& truth, int order) {
  const Eigen::Matrix3f R = est.linear() * truth.linear().transpose();
  float e = std::atan2(R(1, 0), R(0, 0));
  if (order > 1) {
    const float period = 2 * kPi / static_cast<float>(order);
    e -= period * std::round(e / period);
  }
  return e;
}

SizeTrial size_trial(const SizeShape& s, const ModelDatabase& db, std::uint64_t seed, const PipelineConfig& pcfg, bool frames = false) {
  std::mt19937 rng(static_cast<std::uint32_t>(seed * 7919 + 17));
  std::uniform_real_distribution<float> ux(-0.25f, 0.25f), uy(-0.15f, 0.15f), ua(-kPi, kPi), uyaw(0, 360);
  const float x = ux(rng), y = uy(rng), dir = ua(rng), yaw = uyaw(rng);
  const float len = 0.05f;
  constexpr int kRest = 5, kFrames = 5 + 15 + 3;
  char yaml[600];
  std::snprintf(yaml, sizeof yaml,
                "frames: %d\nseed: %llu\nobjects:\n  - {name: obj, model: %s, path: {waypoints: [[%.4f, %.4f], [%.4f, %.4f]], speed: 0.10, "
                "start: %.4f, yaw_offset_deg: %.2f}}\n",
                kFrames, static_cast<unsigned long long>(seed), s.file.c_str(), static_cast<double>(x), static_cast<double>(y),
                static_cast<double>(x + len * std::cos(dir)), static_cast<double>(y + len * std::sin(dir)), kRest / 30.0,
                static_cast<double>(yaw));
  const sim::Simulator sim(sim::parse_scenario(yaml, "recognition_sweep_bench", ".", g_overrides));
  std::optional<Perception> perception;
  PipelineTable table;
  SizeTrial t;
  int id = -1;
  bool broken = false;
  BopFrame f;
  for (int i = 0; i < kFrames; ++i) {
    sim.frame(i, f);
    if (i == 0) {
      table = pipeline_table(sim, f);
      perception.emplace(db, sim.depth_camera(), table.T_table_camera, pcfg);
    }
    const FrameResult r = perception->process(f.depth, f.timestamp_s);
    const Pose truth = table.T_fit_sim * sim.state_at(f.timestamp_s).T_table_object[0];
    const TrackedObject* o = nullptr;
    for (const auto& ob : r.objects)
      if (ob.status != TrackStatus::lost && (id < 0 || ob.id == id)) o = &ob;
    if (id < 0) {
      if (!o) continue;
      id = o->id;
      t.recognised = true;
      t.latency = i;
    }
    if (!o) {
      broken = true;
      t.note = "lost in frame " + std::to_string(i);
      break;
    }
    const float ea = axis_error(o->T_table_object, truth), er = rotation_error(o->T_table_object, truth, s.symmetry);
    if (i == t.latency) t.first_axis = ea, t.first_rot = er;
    if (frames)
      std::fprintf(stderr, "  seed %llu frame %2d %-10s dx %+6.2f dy %+6.2f mm yaw %+6.2f deg conf %.2f%s%s\n",
                   static_cast<unsigned long long>(seed), i, o->status == TrackStatus::recognised ? "recognised" : "tracked",
                   static_cast<double>(o->T_table_object.translation().x() - truth.translation().x()) * 1e3,
                   static_cast<double>(o->T_table_object.translation().y() - truth.translation().y()) * 1e3,
                   static_cast<double>(signed_yaw_error(o->T_table_object, truth, s.symmetry) / kDeg), static_cast<double>(o->confidence),
                   o->moving ? " moving" : "", o->ambiguous ? " ambiguous" : "");
    (i < kRest ? t.rest_rot : t.slide_rot) = std::max(i < kRest ? t.rest_rot : t.slide_rot, er);
    t.worst_axis = std::max(t.worst_axis, ea);
    t.worst_rot = std::max(t.worst_rot, er);
  }
  t.tracked = t.recognised && !broken && t.worst_axis <= 0.003f && t.worst_rot <= 5 * kDeg;
  return t;
}

int run_size(int trials, bool verbose, bool frames, const std::string& only, const PipelineConfig& pcfg) {
  TempDir tmp;
  std::vector<SizeShape> shapes;
  for (const float side : {0.02f, 0.025f, 0.03f, 0.04f, 0.05f})
    for (const float h : {0.01f, 0.015f, 0.02f}) {
      SizeShape s;
      s.side = side, s.height = h;
      s.label = "box " + fmt("%g", side * 100) + " × " + fmt("%g", side * 100) + " × " + fmt("%g", h * 100);
      s.file = (tmp.path / ("box_" + std::to_string(shapes.size()) + ".ply")).string();
      save_ply(s.file, sim::box(side, side, h));
      shapes.push_back(s);
    }
  for (const float side : {0.02f, 0.025f, 0.03f, 0.04f, 0.05f}) {
    SizeShape s;
    s.is_box = false, s.side = side, s.height = side / 2, s.symmetry = 1;
    s.label = "blob " + fmt("%g", side * 100) + " × " + fmt("%g", side * 100) + " × " + fmt("%g", side * 50);
    s.file = (tmp.path / ("blob_" + std::to_string(shapes.size()) + ".ply")).string();
    save_ply(s.file, sized_blob(side, side, side / 2, 3));
    shapes.push_back(s);
  }

  std::printf("### Minimum object size (§9.1)\n\n");
  std::printf("Whole pipeline (`perception::Perception`, default configuration = the paper's Kinect v2 values), camera 95 cm above the "
              "table, simulator noise; %d trials per shape (random place, yaw and slide direction, one seed each): 5 frames at rest, "
              "then a 5 cm slide at 10 cm/s (23 frames in all). *Tracked*: from recognition (the first report) on never lost and every "
              "frame within 3 mm per axis and 5° (modulo the shape's rotational symmetry). *Passes*: every trial recognised and tracked. "
              "Frames to recognition: of the first report; an object whose yaw one frame fixes worse than %.1f° is reported after its "
              "yaw is fitted over %d frames (`PipelineConfig::confirm_frames`). Database: the shape alone. %s\n\n",
              trials, static_cast<double>(pcfg.confirm_yaw_sigma / kDeg), pcfg.confirm_frames, handed_in().c_str());
  std::printf("| shape (cm) | recognised | frames to recognition (median / max) | tracked over the slide | worst error (mm / °) | passes |\n");
  std::printf("|---|---:|---:|---:|---:|:---:|\n");
  const SizeShape* smallest_box = nullptr;
  const SizeShape* smallest_blob = nullptr;
  bool target_box = false, target_blob = false;
  for (const SizeShape& s : shapes) {
    if (!only.empty() && s.label.find(only) == std::string::npos) continue;
    ModelDatabase db;
    db.add(ObjectModel("obj", load_mesh(s.file)));
    if (verbose) std::fprintf(stderr, "%s: the database's symmetry order %d (scored modulo %d)\n", s.label.c_str(), db.symmetry_order(0), s.symmetry);
    int rec = 0, tracked = 0;
    std::vector<int> lat;
    float wa = 0, wr = 0;
    for (int k = 0; k < trials; ++k) {
      const SizeTrial t = size_trial(s, db, 100 + static_cast<std::uint64_t>(k), pcfg, frames);
      rec += t.recognised;
      tracked += t.tracked;
      if (t.recognised) {
        lat.push_back(t.latency);
        wa = std::max(wa, t.worst_axis);
        wr = std::max(wr, t.worst_rot);
      }
      if (verbose)
        std::fprintf(stderr, "%s trial %d: rec %d lat %d tracked %d axis %.2f mm rot %.2f deg (first %.2f mm %.2f deg, rest %.2f slide %.2f) %s\n",
                     s.label.c_str(), k, t.recognised, t.latency, t.tracked, static_cast<double>(t.worst_axis) * 1e3,
                     static_cast<double>(t.worst_rot / kDeg), static_cast<double>(t.first_axis) * 1e3, static_cast<double>(t.first_rot / kDeg),
                     static_cast<double>(t.rest_rot / kDeg), static_cast<double>(t.slide_rot / kDeg), t.note.c_str());
    }
    std::sort(lat.begin(), lat.end());
    const bool pass = rec == trials && tracked == trials;
    const std::string latency = lat.empty() ? "–" : std::to_string(lat[lat.size() / 2]) + " / " + std::to_string(lat.back());
    const std::string err = lat.empty() ? "–" : fmt("%.1f", wa * 1e3) + " / " + fmt("%.1f", wr / kDeg);
    std::printf("| %s | %d / %d | %s | %d / %d | %s | %s |\n", s.label.c_str(), rec, trials, latency.c_str(), tracked, trials, err.c_str(),
                pass ? "yes" : "no");
    std::fflush(stdout);
    // Smallest that passes: by footprint area, then height.
    const auto smaller = [](const SizeShape* a, const SizeShape& b) {
      return !a || b.side < a->side || (b.side == a->side && b.height < a->height);
    };
    if (pass && s.is_box && smaller(smallest_box, s)) smallest_box = &s;
    if (pass && !s.is_box && smaller(smallest_blob, s)) smallest_blob = &s;
    if (std::abs(s.side - 0.03f) < 1e-4f && std::abs(s.height - 0.015f) < 1e-4f) (s.is_box ? target_box : target_blob) = pass;
  }
  std::printf("\n| | paper | ours: smallest passing | target | met |\n|---|---|---|---|:---:|\n");
  std::printf("| box | 5 × 5 × 2 cm | %s | 3 × 3 × 1.5 cm | %s |\n", smallest_box ? smallest_box->label.c_str() : "none",
              target_box ? "yes" : "no");
  std::printf("| blob | 5 × 5 × 2 cm | %s | 3 × 3 × 1.5 cm | %s |\n\n", smallest_blob ? smallest_blob->label.c_str() : "none",
              target_blob ? "yes" : "no");
  return 0;
}

// ---- random placements among distractors ----

struct Item {
  std::string name;   // model name (database) or distractor label
  std::string model;  // shipped shape name or mesh file
  int symmetry = 1;
  float radius = 0;   // metres: half the top-view diagonal
};

int run_placements(int trials, bool verbose, const PipelineConfig& pcfg) {
  TempDir tmp;
  const auto file = [&](const std::string& name, const TriangleMesh& m) {
    const std::string p = (tmp.path / (name + ".ply")).string();
    save_ply(p, m);
    return p;
  };
  // Every shipped tangible, plus the two smallest of the size study.
  std::vector<Item> tangibles = {{"relief_map", "relief_map", 1},      {"toy_car", "toy_car", 1},
                                 {"box_5x5x2", "box_5x5x2", 4},        {"box_3x3x2", "box_3x3x2", 4},
                                 {"box_10x6x3", "box_10x6x3", 2},      {"rounded_box_6x4x3", "rounded_box_6x4x3", 2},
                                 {"cylinder_4x6", "cylinder_4x6", 0},  {"sphere_5", "sphere_5", 0},
                                 {"blob_small", "blob_small", 1},      {"blob_medium", "blob_medium", 1},
                                 {"box_3x3x1.5", file("box_3x3x1.5", sim::box(0.03f, 0.03f, 0.015f)), 4},
                                 {"blob_3x3x1.5", file("blob_3x3x1.5", sized_blob(0.03f, 0.03f, 0.015f, 3)), 1}};
  std::vector<Item> distractors = {{"mug", "mug"},
                                   {"keyboard", "keyboard"},
                                   {"pen", "pen"},
                                   {"box 7 × 4 × 3", file("d_box_7x4x3", sim::box(0.07f, 0.04f, 0.03f))},
                                   {"box 10 × 6 × 2", file("d_box_10x6x2", sim::box(0.10f, 0.06f, 0.02f))},
                                   {"box 4 × 4 × 2", file("d_box_4x4x2", sim::box(0.04f, 0.04f, 0.02f))},
                                   {"box 3 × 2 × 1.5", file("d_box_3x2x1.5", sim::box(0.03f, 0.02f, 0.015f))}};
  ModelDatabase db;
  for (auto& t : tangibles) {
    TriangleMesh m = t.model.find('/') == std::string::npos ? sim::make_shape(t.model) : load_mesh(t.model);
    const Eigen::Vector3f sz = m.bounds().size();
    t.radius = 0.5f * std::hypot(sz.x(), sz.y());
    db.add(ObjectModel(t.name, std::move(m)));
  }
  for (auto& d : distractors) {
    const TriangleMesh m = d.model.find('/') == std::string::npos ? sim::make_shape(d.model) : load_mesh(d.model);
    d.radius = 0.5f * std::hypot(m.bounds().size().x(), m.bounds().size().y());
  }

  struct PerModel {
    int placed = 0, recognised = 0, accurate = 0;
    std::vector<int> latency;
    std::vector<float> err_mm;
  };
  std::map<std::string, PerModel> stats;
  std::map<std::string, int> distractor_placed, distractor_accepted;
  int wrong_model = 0, phantom = 0, rec_frames = 0;
  std::vector<std::string> events;
  constexpr int kFrames = 20, kPerTrial = 4, kDistractors = 3;
  std::mt19937 order_rng(7);
  std::vector<size_t> queue;
  for (int t = 0; t < trials; ++t) {
    std::mt19937 rng(static_cast<std::uint32_t>(1000 + t));
    // Tangibles in turn (each the same number of times), distractors drawn at random.
    std::vector<const Item*> items;
    for (int k = 0; k < kPerTrial; ++k) {
      if (queue.empty()) {
        for (size_t i = 0; i < tangibles.size(); ++i) queue.push_back(i);
        std::shuffle(queue.begin(), queue.end(), order_rng);
      }
      items.push_back(&tangibles[queue.back()]);
      queue.pop_back();
    }
    std::vector<size_t> dix(distractors.size());
    for (size_t i = 0; i < dix.size(); ++i) dix[i] = i;
    std::shuffle(dix.begin(), dix.end(), rng);
    for (int k = 0; k < kDistractors; ++k) items.push_back(&distractors[dix[static_cast<size_t>(k)]]);
    // Places: inside the camera's view with a margin to its border (clusters touching it are
    // bodies), 3 cm between bounding circles (clusters closer than 2 cm merge).
    std::uniform_real_distribution<float> uyaw(-180, 180);
    std::vector<Eigen::Vector3f> poses;  // x, y, yaw_deg
    for (const Item* it : items) {
      const float mx = 0.50f - it->radius, my = 0.36f - it->radius;
      std::uniform_real_distribution<float> ux(-mx, mx), uy(-my - 0.03f, my - 0.03f);
      Eigen::Vector3f p = Eigen::Vector3f::Zero();
      bool ok = false;
      for (int attempt = 0; attempt < 500 && !ok; ++attempt) {
        p = {ux(rng), uy(rng), uyaw(rng)};
        ok = true;
        for (size_t j = 0; j < poses.size(); ++j)
          ok = ok && (p.head<2>() - poses[j].head<2>()).norm() > it->radius + items[j]->radius + 0.03f;
      }
      if (!ok) p = {9, 9, 0};  // no room: left off the table (not counted)
      poses.push_back(p);
    }
    std::string yaml = "frames: " + std::to_string(kFrames) + "\nseed: " + std::to_string(500 + t) +
                       "\ntable:\n  items:\n    - {kind: document, centre: [0.2, 0.1], angle_deg: 15}\n"
                       "    - {kind: document, centre: [-0.25, -0.15], angle_deg: -30}\nobjects:\n";
    bool any_object = false;
    for (size_t i = 0; i < kPerTrial; ++i) {
      if (poses[i].x() > 5) continue;
      any_object = true;
      yaml += "  - {name: o" + std::to_string(i) + ", model: " + items[i]->model + ", pose: [" + fmt("%.4f", poses[i].x()) + ", " +
              fmt("%.4f", poses[i].y()) + ", " + fmt("%.2f", poses[i].z()) + "]}\n";
    }
    if (!any_object) continue;
    yaml += "clutter:\n";
    for (size_t i = kPerTrial; i < items.size(); ++i) {
      if (poses[i].x() > 5) continue;
      yaml += "  - {model: " + items[i]->model + ", pose: [" + fmt("%.4f", poses[i].x()) + ", " + fmt("%.4f", poses[i].y()) + ", " +
              fmt("%.2f", poses[i].z()) + "]}\n";
      ++distractor_placed[items[i]->name];
    }
    const sim::Simulator sim(sim::parse_scenario(yaml, "recognition_sweep_bench", ".", g_overrides));
    std::optional<Perception> perception;
    PipelineTable table;
    // Placed tangibles, in scenario order.
    std::vector<size_t> placed;
    for (size_t i = 0; i < kPerTrial; ++i)
      if (poses[i].x() <= 5) placed.push_back(i);
    std::vector<int> first(placed.size(), -1);
    std::vector<float> err(placed.size(), 0);
    std::vector<bool> acc(placed.size(), false);
    std::map<int, bool> reported_ids;
    BopFrame f;
    for (int fi = 0; fi < kFrames; ++fi) {
      sim.frame(fi, f);
      if (fi == 0) {
        table = pipeline_table(sim, f);
        perception.emplace(db, sim.depth_camera(), table.T_table_camera, pcfg);
      }
      const FrameResult r = perception->process(f.depth, f.timestamp_s);
      sim::SceneState st = sim.state_at(f.timestamp_s);
      for (Pose& T : st.T_table_object) T = table.T_fit_sim * T;  // the truth in the pipeline's table frame
      for (const auto& o : r.objects) {
        if (o.status != TrackStatus::recognised) continue;
        ++rec_frames;
        // Which placed thing is it? The nearest by top-view centre.
        const Eigen::Vector2f at = o.T_table_object.translation().head<2>();
        float best = 1e9f;
        int best_item = -1;  // index into items
        int best_obj = -1;   // index into placed (tangible) or -1
        for (size_t k = 0; k < placed.size(); ++k) {
          const float d = (st.T_table_object[k].translation().head<2>() - at).norm();
          if (d < best) best = d, best_item = static_cast<int>(placed[k]), best_obj = static_cast<int>(k);
        }
        for (size_t i = kPerTrial; i < items.size(); ++i) {
          if (poses[i].x() > 5) continue;
          const float d = ((table.T_fit_sim * Eigen::Vector3f(poses[i].x(), poses[i].y(), 0)).head<2>() - at).norm();
          if (d < best) best = d, best_item = static_cast<int>(i), best_obj = -1;
        }
        std::string where = "trial " + std::to_string(t) + " frame " + std::to_string(fi) + ": '" + o.model_name + "' ";
        const bool is_false = best_obj < 0 || best_item < 0 || items[static_cast<size_t>(best_item)]->name != o.model_name;
        if (verbose && (is_false || first[static_cast<size_t>(best_obj)] < 0)) {
          // The false report's own numbers: recognise the cluster under it again, alone.
          const PreprocessResult pre = preprocess(f.depth, pixel_rays(sim.depth_camera()), table.T_table_camera, pcfg.preprocess);
          for (const Cluster& c : pre.clusters) {
            if (c.touches_border || c.points_table.empty()) continue;
            Eigen::Vector2f mean = Eigen::Vector2f::Zero();
            for (const auto& q : c.points_table) mean += q.head<2>();
            mean /= static_cast<float>(c.points_table.size());
            if ((mean - at).norm() > 0.02f) continue;
            const RecognitionResult rr = recognize(c.points_table, db, pcfg.recognition);
            where += "(alone: " + (rr.found ? db.model(static_cast<size_t>(rr.model)).name() : "- " + rr.reason) +
                     fmt(", score %.2f mm", static_cast<double>(rr.score) * 1e3) + fmt(", coverage %.2f", static_cast<double>(rr.coverage)) +
                     fmt(", outliers %.3f", static_cast<double>(rr.outlier_share)) + fmt(", widths %.2f", static_cast<double>(rr.extent_ratio)) +
                     fmt(", widths max %.2f", static_cast<double>(rr.extent_ratio_max)) + fmt(", %.0f points) ", static_cast<double>(c.points_table.size()));
          }
          if (!is_false) std::fprintf(stderr, "true: %s\n", where.c_str());
        }
        if (best_item < 0 || best > items[static_cast<size_t>(best_item)]->radius + 0.02f) {
          ++phantom;
          events.push_back(where + "where nothing is");
        } else if (best_obj < 0) {
          ++distractor_accepted[items[static_cast<size_t>(best_item)]->name];
          events.push_back(where + "on the " + items[static_cast<size_t>(best_item)]->name);
        } else if (items[static_cast<size_t>(best_item)]->name != o.model_name) {
          ++wrong_model;
          events.push_back(where + "on the " + items[static_cast<size_t>(best_item)]->name);
        } else if (first[static_cast<size_t>(best_obj)] < 0) {
          const size_t k = static_cast<size_t>(best_obj);
          first[k] = fi;
          const Pose& truth = st.T_table_object[k];
          err[k] = axis_error(o.T_table_object, truth);
          acc[k] = err[k] <= 0.003f && rotation_error(o.T_table_object, truth, items[placed[k]]->symmetry) <= 5 * kDeg;
        }
      }
    }
    for (size_t k = 0; k < placed.size(); ++k) {
      PerModel& pm = stats[items[placed[k]]->name];
      ++pm.placed;
      if (first[k] >= 0) {
        ++pm.recognised;
        pm.latency.push_back(first[k]);
        pm.err_mm.push_back(err[k] * 1e3f);
        pm.accurate += acc[k];
      } else if (verbose) {
        std::fprintf(stderr, "trial %d: %s at (%.3f, %.3f, %.0f°) never recognised\n", t, items[placed[k]]->name.c_str(),
                     static_cast<double>(poses[placed[k]].x()), static_cast<double>(poses[placed[k]].y()),
                     static_cast<double>(poses[placed[k]].z()));
      }
    }
  }

  std::printf("### Recognition over random placements among distractors\n\n");
  std::printf("Whole pipeline, %d trials of %d still frames; in each, four tangibles (every model in turn) and three distractors drawn "
              "from mug, keyboard, pen and four unknown boxes at random places (3 cm or more apart, inside the camera's view) and yaws, "
              "two printed documents on the table. Database: all %zu models below. *Recognised*: the model reported at that object "
              "(first report's position within the object's radius + 2 cm); *accurate*: that first pose within 3 mm per axis and 5° "
              "(modulo symmetry); frames to recognition from the first frame. %s\n\n",
              trials, kFrames, tangibles.size(), handed_in().c_str());
  std::printf("| model | placed | recognised | accurate | frames to recognition (median / max) | first-pose error, median (mm) |\n");
  std::printf("|---|---:|---:|---:|---:|---:|\n");
  int placed_all = 0, rec_all = 0;
  for (const Item& t : tangibles) {
    PerModel& pm = stats[t.name];
    placed_all += pm.placed;
    rec_all += pm.recognised;
    std::sort(pm.latency.begin(), pm.latency.end());
    std::sort(pm.err_mm.begin(), pm.err_mm.end());
    const std::string lat = pm.latency.empty() ? "–" : std::to_string(pm.latency[pm.latency.size() / 2]) + " / " + std::to_string(pm.latency.back());
    const std::string e = pm.err_mm.empty() ? "–" : fmt("%.2f", pm.err_mm[pm.err_mm.size() / 2]);
    std::printf("| %s | %d | %d | %d | %s | %s |\n", t.name.c_str(), pm.placed, pm.recognised, pm.accurate, lat.c_str(), e.c_str());
  }
  int accepted_all = 0;
  std::string per_distractor;
  for (const auto& [name, n] : distractor_placed) {
    const int a = distractor_accepted.count(name) ? distractor_accepted[name] : 0;
    accepted_all += a;
    per_distractor += (per_distractor.empty() ? "" : ", ") + name + " " + std::to_string(a) + " of " + std::to_string(n);
  }
  std::printf("\nDistractors accepted as a model (per placement): %s.\n\n", per_distractor.c_str());
  std::printf("| | paper | ours | target | met |\n|---|---|---|---|:---:|\n");
  std::printf("| recognition rate, all placements | – | %.1f %% (%d of %d) | – | – |\n", 100.0 * rec_all / std::max(1, placed_all), rec_all,
              placed_all);
  const int false_all = accepted_all + wrong_model + phantom;
  std::printf("| false recognitions (distractor taken for a model / wrong model / where nothing is) | – | %d (%d / %d / %d) of %d reports | none | %s |\n\n",
              false_all, accepted_all, wrong_model, phantom, rec_frames, false_all == 0 ? "yes" : "no");
  for (const auto& e : events) std::printf("- false: %s\n", e.c_str());
  if (!events.empty()) std::printf("\n");
  return 0;
}

// Diagnostics: each tangible and distractor alone at a few random poses, its cluster cut out
// with the simulator's instance image, recognised against the whole database.
int run_probe(int trials) {
  TempDir tmp;
  std::vector<std::pair<std::string, TriangleMesh>> models;
  for (const char* n : {"relief_map", "toy_car", "box_5x5x2", "box_3x3x2", "box_10x6x3", "rounded_box_6x4x3", "cylinder_4x6", "sphere_5",
                        "blob_small", "blob_medium"})
    models.emplace_back(n, sim::make_shape(n));
  models.emplace_back("box_3x3x1.5", sim::box(0.03f, 0.03f, 0.015f));
  models.emplace_back("blob_3x3x1.5", sized_blob(0.03f, 0.03f, 0.015f, 3));
  std::vector<std::pair<std::string, TriangleMesh>> things;
  for (const auto& [n, m] : models) things.emplace_back(n, TriangleMesh(m));
  things.emplace_back("d_box_7x4x3", sim::box(0.07f, 0.04f, 0.03f));
  things.emplace_back("d_box_10x6x2", sim::box(0.10f, 0.06f, 0.02f));
  things.emplace_back("d_box_4x4x2", sim::box(0.04f, 0.04f, 0.02f));
  things.emplace_back("d_box_3x2x1.5", sim::box(0.03f, 0.02f, 0.015f));
  things.emplace_back("mug", sim::make_shape("mug"));
  things.emplace_back("pen", sim::make_shape("pen"));
  ModelDatabase db;
  for (auto& [n, m] : models) db.add(ObjectModel(n, std::move(m)));
  for (size_t k = 0; k < things.size(); ++k) {
    const std::string file = (tmp.path / (things[k].first + ".ply")).string();
    save_ply(file, things[k].second);
    for (int t = 0; t < trials; ++t) {
      std::mt19937 rng(static_cast<std::uint32_t>(31 * k + static_cast<size_t>(t)));
      std::uniform_real_distribution<float> ux(-0.3f, 0.3f), uy(-0.2f, 0.2f), uyaw(-180, 180);
      const float x = ux(rng), y = uy(rng), yaw = uyaw(rng);
      const std::string yaml = "frames: 1\nseed: " + std::to_string(t + 1) + "\nobjects:\n  - {model: " + file + ", pose: [" + fmt("%.4f", x) +
                               ", " + fmt("%.4f", y) + ", " + fmt("%.1f", yaw) + "]}\n";
      const sim::Simulator sim(sim::parse_scenario(yaml, "probe"));
      const BopFrame f = sim.frame(0);
      std::vector<Eigen::Vector3f> cluster;
      for (int v = 0; v < f.depth.height; ++v)
        for (int u = 0; u < f.depth.width; ++u) {
          const float d = f.depth.at(u, v);
          if (d <= 0 || f.instances.at(u, v) != sim::kInstanceObject) continue;
          const Eigen::Vector3f p = sim.T_table_camera() * f.camera.unproject(u, v, d).cast<float>();
          if (p.z() > 0.0025f) cluster.push_back(p);
        }
      const RecognitionResult r = recognize(cluster, db);
      const Pose truth = planar_pose(x, y, 0, yaw * kDeg);
      std::printf("%-14s %d: %-14s score %.2f cov %.2f out %.3f widths %.2f / %.2f err %.2f mm %.1f deg %s\n", things[k].first.c_str(), t,
                  r.found ? db.model(static_cast<size_t>(r.model)).name().c_str() : "-", static_cast<double>(r.score) * 1e3,
                  static_cast<double>(r.coverage), static_cast<double>(r.outlier_share), static_cast<double>(r.extent_ratio),
                  static_cast<double>(r.extent_ratio_max),
                  r.found ? static_cast<double>(axis_error(r.T_table_object, truth)) * 1e3 : 0.0,
                  r.found ? static_cast<double>(rotation_error(r.T_table_object, truth, 1) / kDeg) : 0.0, r.reason.c_str());
    }
  }
  return 0;
}


// Diagnostics for the size sweep's yaw: a shape at rest at `trials` random places; for each, the
// tracker's last ICP stage (1 cm cut-off, Tukey, no motion prior) started from the true pose
// turned by a yaw offset, and where it ends; the points' yaw information and what share of a
// frame's update it would get against the tracker's 1° motion prior.
int run_probe_yaw(int trials, const std::string& only) {
  TempDir tmp;
  std::vector<std::pair<std::string, TriangleMesh>> shapes = {
      {"box 3 × 3 × 1.5", sim::box(0.03f, 0.03f, 0.015f)}, {"blob 3 × 3 × 1.5", sized_blob(0.03f, 0.03f, 0.015f, 3)},
      {"box 5 × 5 × 2", sim::box(0.05f, 0.05f, 0.02f)},    {"blob 5 × 5 × 2.5", sized_blob(0.05f, 0.05f, 0.025f, 3)}};
  const TrackerConfig tc;
  for (auto& [label, mesh] : shapes) {
    if (!only.empty() && label.find(only) == std::string::npos) continue;
    const std::string file = (tmp.path / "shape.ply").string();
    save_ply(file, mesh);
    const ObjectModel model("obj", load_mesh(file));
    // How much of the shape a turn moves: the samples a camera above sees (normal up, z > 0.3)
    // turned about the top view's centre, their mean point-to-plane distance to the model.
    {
      const PointSet& cloud = model.tracking();
      Eigen::Vector2f c = Eigen::Vector2f::Zero();
      for (const auto& q : cloud.points) c += q.head<2>();
      c /= static_cast<float>(cloud.size());
      std::printf("%-17s turned by:", label.c_str());
      for (const float deg : {2.0f, 5.0f, 10.0f, 20.0f, 45.0f, 90.0f, 180.0f}) {
        const Eigen::Matrix3f Rz = Eigen::AngleAxisf(deg * kDeg, Eigen::Vector3f::UnitZ()).toRotationMatrix();
        double sum = 0;
        int n = 0;
        for (size_t i = 0; i < cloud.size(); ++i) {
          if (cloud.normals[i].z() < 0.3f) continue;
          Eigen::Vector3f q = cloud.points[i];
          q.head<2>() -= c;
          q = Rz * q;
          q.head<2>() += c;
          const NearestResult nn = model.nearest(q);
          sum += std::abs((q - cloud.points[static_cast<size_t>(nn.index)]).dot(cloud.normals[static_cast<size_t>(nn.index)]));
          ++n;
        }
        std::printf(" %g° %.3f mm", static_cast<double>(deg), 1e3 * sum / std::max(1, n));
      }
      std::printf(" (mean distance to itself of the up-facing surface)\n");
    }
    for (int t = 0; t < trials; ++t) {
      std::mt19937 rng(static_cast<std::uint32_t>(77 + t));
      std::uniform_real_distribution<float> ux(-0.25f, 0.25f), uy(-0.15f, 0.15f), uyaw(-180, 180);
      const float x = ux(rng), y = uy(rng), yaw = uyaw(rng);
      const std::string yaml = "frames: 1\nseed: " + std::to_string(t + 1) + "\nobjects:\n  - {model: " + file + ", pose: [" + fmt("%.4f", x) +
                               ", " + fmt("%.4f", y) + ", " + fmt("%.1f", yaw) + "]}\n";
      const sim::Simulator sim(sim::parse_scenario(yaml, "probe"));
      const BopFrame f = sim.frame(0);
      const PreprocessResult pre = preprocess(f.depth, pixel_rays(sim.depth_camera()), sim.T_table_camera(), PreprocessConfig{});
      const Pose truth = sim.state_at(f.timestamp_s).T_table_object[0];
      const std::vector<Eigen::Vector3f> box = points_in_model_box(pre.above_points_table, model, truth, tc.box_margin);
      IcpConfig icp;
      icp.planar = true;
      icp.cutoffs = {tc.cutoffs.back()};
      icp.tukey_scale = tc.tukey_scale;
      icp.max_iterations_per_stage = 50;
      const IcpResult at = align_icp(box, model, truth, icp);
      const double info = at.yaw_information;
      const double w_prior = std::pow(tc.prior_noise_sigma / tc.prior_yaw_sigma, 2.0f);
      std::printf("%-17s place %d: %zu box points, yaw information %.2e m² (points alone: σ %.2f°; share against the 1° prior %.2f); from offset:",
                  label.c_str(), t, box.size(), info, std::sqrt(tc.prior_noise_sigma * tc.prior_noise_sigma / std::max(1e-12, info)) / kDeg,
                  info / (info + w_prior));
      for (const float off : {-12.0f, -8.0f, -4.0f, 0.0f, 4.0f, 8.0f, 12.0f}) {
        Pose start = truth;
        start.linear() = Eigen::AngleAxisf(off * kDeg, Eigen::Vector3f::UnitZ()).toRotationMatrix() * truth.linear();
        const IcpResult r = align_icp(box, model, start, icp);
        std::printf(" %+.0f→%+.1f", static_cast<double>(off),
                    static_cast<double>(signed_yaw_error(r.T_table_object, truth, label.rfind("box", 0) == 0 ? 4 : 1) / kDeg));
      }
      // The same from the true pose on 8 more frames of the still scene (new noise each): the
      // frame-to-frame spread (noise, averages out at rest) against the mean (bias, does not).
      const std::string yaml8 = "frames: 8\nseed: " + std::to_string(t + 1) + "\nobjects:\n  - {model: " + file + ", pose: [" + fmt("%.4f", x) +
                                ", " + fmt("%.4f", y) + ", " + fmt("%.1f", yaw) + "]}\n";
      const sim::Simulator sim8(sim::parse_scenario(yaml8, "probe"));
      double sum = 0, sum2 = 0;
      for (int k = 0; k < 8; ++k) {
        const BopFrame fk = sim8.frame(k);
        const PreprocessResult pk = preprocess(fk.depth, pixel_rays(sim8.depth_camera()), sim8.T_table_camera(), PreprocessConfig{});
        const IcpResult r = align_icp(points_in_model_box(pk.above_points_table, model, truth, tc.box_margin), model, truth, icp);
        const double e = signed_yaw_error(r.T_table_object, truth, label.rfind("box", 0) == 0 ? 4 : 1) / kDeg;
        sum += e, sum2 += e * e;
      }
      const double mean = sum / 8;
      std::printf("; 8 frames from the truth: mean %+.2f° sd %.2f°\n", mean, std::sqrt(std::max(0.0, sum2 / 8 - mean * mean)));
    }
  }
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || (std::string(argv[1]) != "size" && std::string(argv[1]) != "placements" && std::string(argv[1]) != "probe" && std::string(argv[1]) != "probe-yaw")) {
    std::fprintf(stderr, "usage: recognition_sweep_bench size|placements|probe|probe-yaw [--trials N] [--only LABEL] [--verbose]\n");
    return 2;
  }
  const std::string mode = argv[1];
  int trials = mode == "size" ? 4 : mode == "probe" ? 3 : 30;
  bool verbose = false, frames = false;
  std::string only;
  PipelineConfig pcfg;  // placements: --min-coverage, --min-width-ratio override the recognition defaults
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--trials" && i + 1 < argc) trials = std::max(1, std::atoi(argv[++i]));
    else if (a == "--verbose") verbose = true;
    else if (a == "--frames") verbose = frames = true;
    else if (a == "--only" && i + 1 < argc) only = argv[++i];
    else if (a == "--min-coverage" && i + 1 < argc) pcfg.recognition.min_coverage = std::stof(argv[++i]);
    else if (a == "--min-width-ratio" && i + 1 < argc) pcfg.recognition.min_aligned_extent_ratio = std::stof(argv[++i]);
    else if (a == "--max-mean-distance" && i + 1 < argc) pcfg.recognition.max_mean_distance = std::stof(argv[++i]);
    else if (a == "--small-object-size" && i + 1 < argc) pcfg.tracker.small_object_size = std::stof(argv[++i]);
    else if (a == "--no-yaw-rate-observability") pcfg.tracker.yaw_rate_observability = false;
    else if (a == "--confirm-frames" && i + 1 < argc) pcfg.confirm_frames = std::atoi(argv[++i]);
    else if (a == "--confirm-yaw-sigma" && i + 1 < argc) pcfg.confirm_yaw_sigma = std::stof(argv[++i]) * kDeg;
    else if (a == "--table" && i + 1 < argc && (std::string(argv[i + 1]) == "true" || std::string(argv[i + 1]) == "fitted"))
      g_true_table = std::string(argv[++i]) == "true";
    else if (a == "--noise" && i + 1 < argc) g_overrides.push_back(std::string("camera.noise.preset=") + argv[++i]);
    else if (a == "--set" && i + 1 < argc) g_overrides.push_back(argv[++i]);
    else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  if (mode == "probe") return run_probe(trials);
  if (mode == "probe-yaw") return run_probe_yaw(trials, only);
  return mode == "size" ? run_size(trials, verbose, frames, only, pcfg) : run_placements(trials, verbose, pcfg);
}
