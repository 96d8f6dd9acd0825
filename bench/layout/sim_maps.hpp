#pragma once
// Stand-in projectability maps from the simulator's ground truth, for the layout benchmarks
// (until they run on surface::compute_projectability): colour edges and darkness of the table's
// known albedo, clutter objects as unusable, and depth edges from each (noisy) depth frame.
#include <opencv2/core.hpp>

#include "io/bop_scene.hpp"
#include "sim/simulator.hpp"
#include "surface/table_grid.hpp"

namespace flowput::bench {

struct SimTable {
  surface::TableGrid grid;
  cv::Mat1b P_static;   // colour edges + lightness of the albedo; 3D clutter = 255; unseen = 255
  cv::Mat1b obstacles;  // the tangibles' footprints (never covered)
  cv::Mat1b clutter;    // ground truth clutter: documents, notebooks, 3D clutter footprints
  std::vector<Eigen::Vector2f> object_xy;  // the tangibles' positions (table frame)
};

// Heights above the table per cell (metres; NaN where no depth pixel landed) and, optionally,
// the instance id seen there.
cv::Mat1f height_map(const BopFrame& f, const Pose& T_table_camera, const surface::TableGrid& g, cv::Mat1w* instances = nullptr);

// From a noise-free simulator of a static scene (frame 0).
SimTable build_sim_table(const sim::Simulator& clean, const surface::TableGrid& g);

// P for one frame: P_static plus the depth edges of its height map (Sobel, 3 P units per mm).
cv::Mat1b frame_map(const SimTable& t, const cv::Mat1f& height);

}  // namespace flowput::bench
