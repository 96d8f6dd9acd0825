#pragma once
// One depth frame → what lies on the table (§4.1.2–4.1.3), on the organised image: a pixel's
// neighbours are its image neighbours, so no k-d tree of the scene is built.
//
//   1. height above the table per pixel: above the table plane, less the table's own height
//      there when a per-pixel table model is given (table_model.hpp); pixels below
//      height_threshold are the table (or the floor beyond it) and go (§4.1.2);
//   2. isolated-point filter: a remaining pixel needs min_neighbours other remaining pixels
//      within neighbour_radius in 3D, searched in an image window of that radius projected at
//      the pixel's depth (§4.1.2: 5 neighbours in 0.75 cm);
//   3. clusters (§4.1.3): connected components of neighbouring pixels closer than
//      connect_distance in 3D, then components closer than cluster_tolerance merged; a cluster
//      reaching the image border is a body (arms come in from outside the camera's view).
//
// Frames: depth and rays in the camera frame; heights, points and boxes in the table frame
// (z up, z = 0 the table top), metres. Pure function: no shared state; safe to call concurrently.
#include <cstdint>
#include <span>
#include <vector>

#include "core/image.hpp"
#include "core/mesh.hpp"
#include "core/pose.hpp"

namespace flowput::perception {

struct PreprocessConfig {
  float height_threshold = 0.0025f;  // metres above the table; lower is table (§4.1.2: 0.25 cm)
  int min_neighbours = 5;            // other points needed within neighbour_radius (§4.1.2: 5)
  float neighbour_radius = 0.0075f;  // metres (§4.1.2: 0.75 cm)
  // Surfaces seen edge-on (preprocess.cpp, 2b): dropped pixels that form a group of at least
  // grazing_min_group 8-neighbours linked within neighbour_radius, one of them with a kept
  // 8-neighbour within grazing_gap continuing the kept surface (its step bends by at most
  // grazing_max_bend), are kept (a steep finger's last phalanx seen along its axis: one pixel
  // row is 7.5 mm or more of depth there). 0: off (the paper's filter alone), the default: in
  // the random touch benchmark 2 brought back flying pixels under hovering fingers (more hover
  // touches) while touch still rejected the steep tips as too small (docs/PERCEPTION.md).
  int grazing_min_group = 0;         // pixels; 2 when on
  float grazing_gap = 0.02f;         // metres from a group to the kept pixel it continues
  float grazing_max_bend = 0.5236f;  // radians (30°) between that step and the kept surface's previous one
  float connect_distance = 0.01f;    // metres between neighbouring pixels of one component
  // Metres between components that are merged into one cluster. Not the paper's 5 cm: with 5 cm
  // a hand 4 cm away from a tangible, or two tangibles 4 cm apart (common on a cluttered table),
  // become one cluster, and a cluster touching the border is taken for a body as a whole, so the
  // tangible would be lost to recognition while the hand is merely near it. 2 cm still bridges
  // the dropouts a ToF camera leaves on dark or steep parts of one object (≈ 7 pixels at 95 cm)
  // and a hand that is actually touching joins its object either way (touch detection wants it).
  float cluster_tolerance = 0.02f;
  int min_cluster_points = 30;       // pixels; smaller clusters are dropped (a 1.5 cm patch at 95 cm ≈ 33)
  int border_margin_px = 3;          // pixels from the image border that count as "touching" it
  int max_window_px = 12;            // cap on any search window's radius (pixels), bounds the cost
                                     //   for points very close to the camera
  // Fill PreprocessResult::height and ::labels (two per-pixel images, 8 bytes a pixel written
  // every frame). Off, they stay empty and only the per-point outputs are made (above_pixels,
  // above_points_table, above_cluster, clusters): all the pipeline uses.
  bool images = true;
};

struct Cluster {
  std::vector<int> pixels;                    // indices into the image (y * width + x)
  std::vector<Eigen::Vector3f> points_table;  // one per pixel, table frame
  Aabb bounds_table;
  bool touches_border = false;                // a body: arms come in from outside (§4.1.3)
};

struct PreprocessResult {
  Image<float> height;                        // metres above the table per pixel (its model when given), NaN invalid (empty: !images)
  Image<std::int32_t> labels;                 // cluster index per pixel, -1 none (empty: !images)
  std::vector<Cluster> clusters;
  // Every pixel that survived steps 1–2 (in clusters or not), with its table-frame point: what
  // points_in_box takes from.
  std::vector<int> above_pixels;
  std::vector<Eigen::Vector3f> above_points_table;
  std::vector<std::int32_t> above_cluster;    // per above_pixels entry: its cluster index, -1 none
  int table_pixels = 0;                       // valid pixels at or below height_threshold
  int removed_isolated = 0;                   // pixels above the threshold dropped by step 2
  int removed_small = 0;                      // pixels of clusters below min_cluster_points
  double time_ms_height = 0, time_ms_filter = 0, time_ms_cluster = 0;
};

// `rays`: core::pixel_rays(camera) (z = 1, row-major, depth.size() of them). Throws
// std::invalid_argument when the sizes disagree.
// Work buffers of preprocess, a few per pixel. Pass the same one every frame: allocating them
// anew costs more in page faults than the computation (measured 27 ms against 8 ms a frame in
// the pipeline). Not shared between threads.
struct PreprocessScratch {
  std::vector<std::uint8_t> above;                    // per pixel (+ padding): 0 table or invalid, 1 above, 2 kept
  std::vector<std::int32_t> above_list, kept_list;   // the pixels above the table, and those kept (prefixes)
  std::vector<std::int32_t> parent, root_of;  // per pixel: disjoint sets, component numbers
  // Per component (a prefix used; sized to the kept pixels): its root pixel, size and box.
  std::vector<std::int32_t> comp_root, comp_size;
  std::vector<Aabb> comp_box;
  std::vector<float> point_x, point_y, point_z;       // per pixel (+ padding), table frame; valid where above
  // Per pixel (+ padding): which of its right, lower-left, lower and lower-right neighbours are
  // above the table and within connect_distance of it (bits 4–7); 0 for pixels not above. And
  // how many of its eight neighbours are above the table and within neighbour_radius (counted
  // as each pair is compared). Both all zero between calls.
  std::vector<std::uint8_t> edges, near_count;
  // up · ray per pixel for the heights, the rays as x, y, z planes for the points, and the rays
  // and table normal (camera frame) they were computed from: recomputed when those change.
  std::vector<Eigen::Vector3f> rays;
  Eigen::Vector3f up = Eigen::Vector3f::Zero();
  std::vector<float> up_dot, ray_x, ray_y, ray_z;
  // A caller that passes the same vector of rays every call and never changes it (Perception: a
  // const member) points this at it: while preprocess is given that vector and the copy above was
  // made from or checked against it, the comparison with the copy (12 bytes a pixel) is skipped.
  // Null: always compared. `rays_source` is set by preprocess (the vector last checked).
  const std::vector<Eigen::Vector3f>* fixed_rays = nullptr;
  const std::vector<Eigen::Vector3f>* rays_source = nullptr;
  // Use the AVX2 code (the heights 32 pixels a pass, the rest VEX-encoded) when the CPU has it.
  // The output is the same bits either way; false runs the baseline x86-64 code (for tests).
  bool avx2 = true;
};

PreprocessResult preprocess(const DepthImage& depth, const std::vector<Eigen::Vector3f>& rays,
                            const Pose& T_table_camera, const PreprocessConfig& cfg = {});
// The same, reusing `scratch`'s buffers. `table_height`: per pixel the table's height above the
// plane (table frame z, metres; TableModel::heights()), subtracted from each pixel's height;
// empty: the plane is the table. Throws std::invalid_argument when it is neither empty nor one
// per pixel.
PreprocessResult preprocess(const DepthImage& depth, const std::vector<Eigen::Vector3f>& rays, const Pose& T_table_camera,
                            const PreprocessConfig& cfg, PreprocessScratch& scratch, std::span<const float> table_height = {});

// The points (table frame) inside an object's box: `box_object` (its model's bounds, object
// frame) grown by `margin` metres on every side, placed at T_table_object. Give it all surviving
// points of a frame (PreprocessResult::above_points_table), not one cluster, so that a hand
// touching the object does not hide it. Returns table-frame points.
std::vector<Eigen::Vector3f> points_in_box(const std::vector<Eigen::Vector3f>& points_table, const Aabb& box_object,
                                           const Pose& T_table_object, float margin);

}  // namespace flowput::perception
