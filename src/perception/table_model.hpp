#pragma once
// The table per pixel: where the depth camera sees the table top at each pixel, and how noisy
// that pixel is. Height above the table is then the per-pixel difference (preprocess's heights
// pass subtracts heights()), so a table that is not a plane — sagging, warped, boards at slightly
// different heights, a fixed bias field of the depth camera, material offsets — does not leak
// into the clusters the way it does above one plane.
//
//   learning (the first learn_frames frames, or an empty-table capture): per 16 × 16-pixel cell
//     the lower part of the heights above the plane (objects stand on the table, nothing is under
//     it), cells that stand out from their neighbours dropped (an object covering a cell) and
//     filled in from the surrounding ones, interpolated per pixel: the coarse table, averaged
//     over the frames: the smooth table. A pixel within [-learn_below, +learn_above] of it, and
//     not within learn_clearance_px of a raised pixel (an object's or a finger's lowest
//     millimetres), is table in that frame; its depth is averaged over the frames that saw it
//     (mean and variance). The model is the smooth table plus each pixel's own difference
//     from it, shrunk by the share of that difference that is noise (Wiener: a flat table with
//     white noise gets the smooth table, a camera's fixed bias field is kept). Pixels never seen
//     as table (under objects that stood there from the start) take the smooth table: filled in;
//   online (every frame after): wherever preprocess left a pixel at the table (no cluster, no
//     track, no body above it) and its depth is within update_sigmas σ of the model, the mean and
//     variance move towards it (an exponential average; one row in update_row_stride a frame),
//     each pixel by its row window's mean difference (triangular weights: no pattern of the
//     model's error grows from update to update) plus its own difference shrunk by the learned
//     Wiener factor: drift is followed without adding per-pixel noise, objects are not learned
//     (they are above the threshold);
//   the plane: refitted to the learned pixels at the end of learning and every
//     plane_refine_every frames, and the caller's table pose corrected by the smallest rotation
//     and shift onto it (table_plane.hpp: correct_table_pose): it stays the table frame.
//
// Frames: depth and rays in the camera frame; heights along the table frame's z (up), metres.
// Not thread-safe: one per camera, fed in time order.
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "core/pose.hpp"
#include "perception/table_plane.hpp"

namespace flowput::perception {

struct TableModelConfig {
  bool enabled = true;              // off: height above the plane alone (no per-pixel model)
  int learn_frames = 10;            // frames averaged before the model counts as learned
  int cell_px = 16;                 // pixels: side of a coarse-table cell (≈ 2.8 cm at 0.95 m, Kinect v2)
  float cell_quantile = 0.3f;       // 0..1: a cell's table height is this quantile of its heights
  float cell_min_share = 0.25f;     // 0..1: a cell needs this share of its pixels near the plane
  float max_warp = 0.012f;          // metres: heights farther from the plane are not table (objects, floor)
  float cell_outlier = 0.005f;      // metres: a cell this far above the median of its 5 × 5 cells is covered
  float learn_above = 0.003f;       // metres above the coarse table still learned as table (≈ 2.3 σ at 1 m)
  float learn_below = 0.010f;       // metres below it (multipath and dark materials read deeper)
  float learn_raised = 0.006f;      // metres above the coarse table: an object or a hand (≈ 4.5 σ at 1 m)
  int learn_clearance_px = 4;       // pixels: not learned this close to a raised one (≈ 1 cm at 1 m, Kinect v2)
  float update_rate = 0.05f;        // 0..1: weight of one observation in the online average
  int update_row_stride = 4;        // rows: each frame updates one row in this many (rotating)
  int update_window_px = 17;        // pixels: a row window whose mean difference (triangular weights) moves every pixel in it
  float update_sigmas = 4.0f;       // a pixel updates within this many σ of its model
  float min_sigma = 0.0008f;        // metres: floor on a pixel's noise
  float fill_sigma = 0.002f;        // metres: the noise given to a filled-in pixel
  float min_modelled_share = 0.2f;  // 0..1 of the pixels: below this no table is modelled
  float min_valid_share = 0.3f;     // 0..1 of the pixels that must have depth
  float moved_distance = 0.01f;     // metres: a learned pixel this much deeper than its model has moved
  float moved_share = 0.2f;         // 0..1 of the sampled learned pixels: more → the camera moved
  int moved_frames = 3;             // frames in a row before the model is learned again
  int plane_refine_every = 30;      // frames between plane refits (0: only at the end of learning)
  float plane_inlier_band = 0.006f; // metres: learned pixels this close to the plane refit it
  float plane_refine_min_m = 0.0003f;  // metres: once learned, smaller shifts of a refit are not applied
  float plane_refine_min_deg = 0.03f;  // degrees: once learned, smaller tilts are not applied (a refit's noise ≈ 0.02°)
};

enum class TableState { none, learning, ready };
const char* to_string(TableState s);

// Where the image is not modelled: a box in pixels (x0, y0 inclusive; x1, y1 exclusive; empty
// when everything is modelled) and the share of the image.
struct ImageRegion {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  float share = 0;  // 0..1
  bool empty() const { return x1 <= x0 || y1 <= y0; }
  std::string describe() const;
};

struct TableStatus {
  TableState state = TableState::none;
  bool ok = false;           // heights() is usable this frame
  std::string message;       // what is wrong (empty when ok and nothing is)
  int frames = 0;            // frames learned so far (up to learn_frames)
  int relearned = 0;         // times the camera moved and the model was learned again
  float valid_share = 0;     // 0..1: pixels with depth this frame
  float modelled_share = 0;  // 0..1: pixels with a table depth (learned or filled)
  float learned_share = 0;   // 0..1: pixels whose table depth was seen (not filled)
  ImageRegion unmodelled;    // pixels with no table depth
  float plane_correction_m = 0, plane_correction_deg = 0;  // last refit's shift and tilt of the table pose
};

class TableModel {
 public:
  TableModel() = default;
  explicit TableModel(const CameraModel& camera, TableModelConfig cfg = {});

  // Per frame, before preprocessing: learns (first frames), notices a camera that moved, refits
  // the plane. `T_table_camera`: the table pose to start from and correct (nullopt: none known,
  // found by a RANSAC fit to the frame); updated in place. Throws std::invalid_argument when the
  // image size is not the camera's.
  const TableStatus& observe(const DepthImage& depth, std::optional<Pose>& T_table_camera);
  // After preprocessing the same frame with heights(): `above` per pixel (PreprocessScratch::
  // above), 0 where the pixel is at the table or invalid. Updates the model there.
  void update(const DepthImage& depth, std::span<const std::uint8_t> above);

  // Per pixel: the table's height above the plane (table frame z), 0 where unmodelled. Empty
  // until the model holds anything (then heights are above the plane alone).
  std::span<const float> heights() const;
  const TableStatus& status() const { return status_; }
  const CameraModel& camera() const { return camera_; }
  const TableModelConfig& config() const { return cfg_; }

  // The model per pixel: table depth (z, metres; NaN unmodelled), its noise σ (metres), and
  // whether it was seen (not filled in).
  float depth(size_t pixel) const { return depth_[pixel]; }
  float sigma(size_t pixel) const;
  bool learned(size_t pixel) const { return seen_[pixel] != 0; }

  // Learned from an empty-table capture (calibration), all frames at once: the same as
  // observing them one by one. Throws std::invalid_argument on sizes that do not match.
  void learn(const std::vector<DepthImage>& frames, std::optional<Pose>& T_table_camera);

  // A file of the model (binary: magic, camera, per-pixel depth, σ and seen flag). load throws
  // InputError naming the file and the reason: unreadable, not a table model, truncated, made
  // for another camera, or values that are not depths. A loaded model counts as learned.
  void save(const std::string& path) const;
  static TableModel load(const std::string& path, const CameraModel& camera, TableModelConfig cfg = {});

 private:
  void reset();
  void set_plane(const Pose& T_table_camera);
  void compute_heights();
  void learn_frame(const DepthImage& depth);
  void finish_learning(std::optional<Pose>& T_table_camera);
  void coarse_table(const DepthImage& depth, std::vector<float>& out) const;
  bool moved(const DepthImage& depth) const;
  void refine_plane(std::optional<Pose>& T_table_camera);
  void update_status(const DepthImage* depth);

  CameraModel camera_;
  TableModelConfig cfg_;
  std::vector<Eigen::Vector3f> rays_;
  std::vector<float> depth_, var_;       // per pixel: table depth (NaN none) and its variance
  std::vector<std::uint8_t> seen_;       // per pixel: 1 learned, 0 filled in or none
  std::vector<double> sum_, sum_sq_;     // per pixel, while learning: depths seen as table
  std::vector<std::uint16_t> count_;
  std::vector<double> smooth_sum_;       // per pixel, while learning: the coarse tables' depths
  std::vector<std::uint16_t> smooth_count_;
  std::vector<float> up_dot_, heights_;  // per pixel: up · ray, and the table's height above the plane
  float bias_var_ = 0;                   // metres²: the variance of the fixed per-pixel bias, as learned
  float up0_ = 0;                        // the plane's camera height term (T_table_camera's z translation)
  bool have_plane_ = false;
  int frames_seen_ = 0, moved_in_row_ = 0, since_refine_ = 0, update_phase_ = 0, status_age_ = 0;
  TableStatus status_;
};

}  // namespace flowput::perception
