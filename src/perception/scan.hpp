#pragma once
// Scanning a new tangible ad hoc (§3: models "can either be provided from an existing file or be
// scanned ad hoc"): depth frames of one unknown object on the table, which the user turns and
// lays down on other sides, fused into one point-cloud model with normals.
//
// Per frame (add_frame):
//   1. preprocess (§4.1.2–4.1.3) against the table plane; the object is the one cluster off the
//      image border (clusters reaching the border are bodies: the user's arm). None, several, or
//      only a border cluster: the frame is skipped with a status saying which;
//   2. the view's normals (PCA of its k nearest points, facing the camera; points moved onto
//      their local plane, which takes out most of the depth noise);
//   3. alignment to the model so far by point-to-plane 6-DoF ICP (own, on a nanoflann k-d tree of
//      the fused cells: the model changes every frame, and perception's ICP needs an ObjectModel,
//      whose sampling and grid would be rebuilt each time): first from the last frame's pose
//      (the object did not move); when that explains too little of the view (the user turned the
//      object or laid it on another side), a search over hypotheses — yaw steps about the vertical
//      times the six sides of the model's principal frame down — each seated on the table and
//      aligned coarse to fine, the best few refined, the winner chosen by overlap and a
//      free-space test (model points the camera should have seen in front of what it saw
//      disprove a pose, so a side is not laid onto the top);
//   4. fusion: every view point goes into a voxel cell of the model frame (mean position,
//      summed normals, frames that saw it). Consecutive frames in which the object did not move
//      (their views coincide in the table frame) form one *rest*.
//   A view that no hypothesis explains (the object laid on its roof: its underside shares little
//   with the model so far) is *deferred*: kept with its depth image for finish().
// finish() (const: it works on copies, the Scanner can go on):
//   5. global re-alignment: a few rounds in which each rest's frames, together, are aligned by ICP
//      to the model fused from all *other* rests (the first rest fixed: it defines the frame);
//      a correction is kept when it passes the free-space test against the rest's own depth image
//      and stays a refinement (global_max_rotation_deg, global_max_shift);
//   6. the deferred rests, in order, searched again against the whole model (now with every other
//      view) and fused when a pose explains at least retry_min_overlap of the view and passes the
//      free-space test; then the global rounds again, with them;
//   7. the final fusion at the re-aligned poses: cells seen in fewer than min_voxel_frames frames
//      or with fewer than min_voxel_neighbours occupied neighbours are outliers and go; the rest
//      is one point per cell with a normal re-estimated over its neighbours and oriented as the
//      views saw it. Nothing is filled in: where no view saw the object (the underside, unless it
//      was laid on its roof or sides), the cloud is open.
//
// Frames: the model frame is the first fused view's table frame (z up, z = 0 the table); the
// result is in its resting frame: that, shifted so that the cloud's top-view centroid is at
// x = y = 0 (the base stays on z = 0, as ObjectModel, recognition and tracking expect). Metres.
// Not thread-safe: one Scanner per scan, fed in time order.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "core/mesh.hpp"
#include "core/point_set.hpp"
#include "core/pose.hpp"
#include "perception/preprocess.hpp"

namespace flowput::perception {

struct ScanConfig {
  float voxel = 0.002f;                    // metres: cell of the fused cloud (one output point per cell)
  // Preprocessing; default: scaled to the camera (sensor_scale.hpp) at its height over the table
  // with noise_sigma_m.
  std::optional<PreprocessConfig> preprocess;
  float noise_sigma_m = 0.00126f;          // metres, axial depth noise at the table (Kinect v2 at 0.95 m)
  int min_object_points = 100;             // pixels: smaller clusters are noise, not the object (3 x 3 cm ≈ 130 at 0.95 m)
  // A cluster off the border with at least this share of the largest one's points is a second
  // object (the frame is skipped); smaller ones within part_distance of the largest are parts of
  // it (steep edges, a wheel of an object on its side), farther ones are dropped.
  float second_object_share = 0.25f;       // 0..1
  float part_distance = 0.03f;             // metres between bounding boxes
  int view_neighbours = 12;                // k nearest points of a view's normal fit
  int max_icp_points = 1500;               // view points used for alignment (evenly strided)
  std::vector<float> track_cutoffs = {0.01f, 0.005f, 0.003f};   // metres, ICP stages from the last pose
  int track_iterations = 12;               // per stage
  std::vector<float> search_cutoffs = {0.03f, 0.015f, 0.008f};  // metres, coarse ICP stages of each hypothesis
  int search_iterations = 8;               // per stage
  int search_points = 300;                 // view points of the coarse hypothesis ICP
  int yaw_steps = 12;                      // hypotheses about the vertical (every 30°)
  bool search_sides = true;                // also the five other sides of the model down (laid on its side)
  int refine_best = 6;                     // hypotheses refined with track_cutoffs
  float inlier_distance = 0.003f;          // metres: a view point this close to the model overlaps it
  float keep_share = 0.75f;                // overlap at the last pose at or above which no search is made
  float min_overlap = 0.25f;               // 0..1: least overlap to fuse a view after a search
  float free_space_margin = 0.008f;        // metres a model point may lie in front of the observed surface
  float max_free_space = 0.08f;            // 0..1 of the model points in view: more in front of it → not this pose
  int min_views = 3;                       // frames fused for a model
  int min_voxel_frames = 2;                // frames that must have seen a cell (flying pixels, one-off noise)
  int min_voxel_neighbours = 3;            // of a cell's 26 neighbours occupied, else isolated
  int final_neighbours = 16;               // k nearest cells of the output normals
  // Rests: a frame whose view lies within inlier_distance of the previous view (both in the table
  // frame) for at least this share shows the object where it was (same rest).
  float still_share = 0.8f;                // 0..1 (measured: 0.90–0.99 for two frames of one rest, ≤ 0.6 after a 45° turn)
  // Global re-alignment in finish(). Off by default: on scan_toy_car it moved the views *away*
  // from the ground truth (median 0.50 → 0.76°, the view laid on its +y side 5.4 → 6.5°; Chamfer
  // 1.02 → 1.05 mm): ICP started at that view's true pose runs to 3.7–4.9° off itself, so the
  // fault is in the shared data (sides seen only at ≥ 71° incidence), which re-aligning cannot mend.
  int global_rounds = 0;                   // passes over all rests (3 is plenty; 0: off)
  std::vector<float> global_cutoffs = {0.01f, 0.005f, 0.003f};  // metres, ICP stages of a rest against the others
  int global_iterations = 12;              // per stage
  float global_max_rotation_deg = 10;      // degrees: a larger correction is not a refinement (kept as it was)
  float global_max_shift = 0.01f;          // metres, the same for the shift of the rest's centroid
  // Deferred views: kept when no pose explains them yet, retried in finish() against the model of
  // all other views.
  bool defer = true;
  int max_deferred_frames = 30;            // frames kept (each keeps its depth image: ≈ 0.9 MB at 512 x 424)
  float retry_min_overlap = 0.3f;          // 0..1: least overlap to fuse a deferred view
};

enum class ScanFrameStatus {
  first,            // fused, the first view: defines the model frame
  tracked,          // fused, aligned from the last pose
  relocated,        // fused, aligned after a search (the object was turned or laid on another side)
  no_object,        // skipped: no cluster on the table at all
  on_border,        // skipped: the only clusters reach the image border (an arm, or the object is cut off)
  several_objects,  // skipped: more than one cluster off the border
  not_aligned,      // skipped: no pose explains the view well enough
  deferred,         // not aligned yet: kept and retried by finish() against the model of all other views
};
const char* to_string(ScanFrameStatus s);

struct ScanFrameResult {
  ScanFrameStatus status = ScanFrameStatus::no_object;
  bool fused() const { return status == ScanFrameStatus::first || status == ScanFrameStatus::tracked || status == ScanFrameStatus::relocated; }
  std::string reason;                      // why skipped (empty when fused)
  int points = 0;                          // the object's cluster points
  float overlap = 0;                       // share of the view within inlier_distance of the model, after alignment
  float free_space = 0;                    // share of the model in view found in front of the observed surface
  float rms = 0;                           // metres, point-to-point distance of the overlapping view points
  int hypotheses = 0;                      // poses tried in a search (0: none made)
  Pose T_model_table = Pose::Identity();   // this frame's table frame → model frame
  double time_ms = 0;
};

// A fused frame as finish() placed it.
struct ScanView {
  int frame = 0;                           // index among the frames given to add_frame (from 0)
  int rest = 0;                            // its rest (frames in which the object did not move), from 0 in order of fusion
  bool deferred = false;                   // deferred by add_frame, fused by finish()'s retry
  Pose T_model_table_sequential = Pose::Identity();  // as first aligned (add_frame, or the retry)
  Pose T_model_table = Pose::Identity();   // after the global re-alignment: the pose it was fused at
};

struct ScanResult {
  PointSet cloud;                          // resting frame, normals outwards
  Pose T_rest_model = Pose::Identity();    // model frame (first view's table frame) → resting frame
  int views = 0;                           // frames fused (deferred ones included)
  int relocations = 0;                     // of them, aligned after a search
  int rests = 0;                           // groups of fused frames in which the object did not move
  int deferred = 0;                        // frames deferred by add_frame
  int deferred_fused = 0;                  // of them, fused by finish()
  std::string deferred_reason;             // why the others were not (empty when all were or none was deferred)
  int global_corrections = 0;              // rest alignments changed by the global re-alignment (all rounds)
  std::vector<ScanView> view_poses;        // every fused frame, in frame order
  int frames = 0;                          // frames given
  int cells = 0;                           // occupied cells before outlier removal
  int removed_outliers = 0;                // cells removed as outliers
};

class Scanner {
 public:
  // `T_table_camera`: the table frame (table_plane.hpp). Throws InputError for a camera without
  // pixels or a voxel size ≤ 0.
  Scanner(const CameraModel& camera, const Pose& T_table_camera, ScanConfig cfg = {});
  ~Scanner();
  Scanner(Scanner&&) noexcept;
  Scanner& operator=(Scanner&&) noexcept;

  // One frame. Throws InputError when the depth image's size is not the camera's.
  ScanFrameResult add_frame(const DepthImage& depth);
  int views() const;
  int frames() const;
  // Diagnostic: how well a pose (this frame's table frame → model frame, e.g. from a simulator's
  // ground truth) explains the frame against the model so far — overlap, free space, rms — and,
  // with `refine`, where ICP (track_cutoffs) takes it from there (T_model_table). Fuses nothing.
  ScanFrameResult evaluate(const DepthImage& depth, const Pose& T_model_table, bool refine = false) const;
  // The fused model, globally re-aligned, deferred views retried (see above; a few seconds for a
  // few dozen views). Throws InputError when fewer than min_views frames were fused by add_frame
  // (saying how many and why the others were skipped).
  ScanResult finish() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A scan against the true surface, both in the same frame: accuracy = mean distance of the scan
// points to the mesh (its surface sampled every `sample_spacing`, so it reads at most ≈ half that
// high), completeness = mean distance of the mesh samples to the scan, Chamfer distance = their
// mean; coverage = share of the mesh samples within coverage_radius. Mesh samples whose normal
// has z below `min_normal_z` (mesh frame) are left out of completeness and coverage: the
// underside the object stood on, which the scan leaves open by design (-1: count everything).
struct ScanComparison {
  float accuracy = 0, accuracy_p95 = 0;    // metres
  float completeness = 0;                  // metres
  float chamfer = 0;                       // metres
  float coverage = 0;                      // 0..1
  int scan_points = 0, mesh_samples = 0;
};
ScanComparison compare_scan(const std::vector<Eigen::Vector3f>& scan, const TriangleMesh& mesh, float sample_spacing = 0.0005f,
                            float coverage_radius = 0.003f, float min_normal_z = -1.0f);

}  // namespace flowput::perception
