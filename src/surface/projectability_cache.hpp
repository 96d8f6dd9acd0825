#pragma once
// Interference (§5.1.5): the colour camera sees FlowPut's own projection, so a projectability
// map computed from it would chase its own tail (project at a good place → the camera sees the
// content there → the place looks bad → move → …). ProjectabilityCache keeps the map and
// refreshes it only where nothing is projected; in projected areas it watches the IR image, which
// does not see the projector's light (the depth camera's IR, or an IR camera with a visible-cut
// filter as in the paper), and reacts where the IR changes markedly.
//
// Per update, per cell (the caller says which cells it projects onto, in table-map cells; the
// mask is grown by projected_margin for stray light and calibration error):
//   - not projected: colour and IR are taken fresh, and become the cell's clean reference;
//   - projected, IR unchanged against the clean reference: the cached colour is kept;
//   - projected, IR changed (|IR / IR_ref − 1| > ir_change_ratio in more than block_share of a
//     block's cells): the block's cells turn stale. A stale cell's colour is a stand-in, the clean
//     colour scaled by IR / IR_ref (a printed document's black ink darkens it, the paper
//     lightens it), so the map turns bad there at once, and the caller is told (stale()) to blank
//     its projection there briefly — as the paper does — or move its content off; the next
//     update in which the cell is not projected refreshes it from the colour camera.
//   - height (and so D) is always fresh: depth is blind to the projector.
// Cells never seen without projection (a start with the projector on) take the fresh colour and
// are stale from the start.
//
// Pure computation (values in, results out) with state; not thread-safe.
#include <opencv2/core.hpp>

#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "core/pose.hpp"
#include "surface/projectability.hpp"
#include "surface/table_map.hpp"

namespace flowput::surface {

struct ProjectabilityCacheConfig {
  ProjectabilityConfig projectability;  // how P is computed from the merged map
  float projected_margin = 0.01f;  // metres the caller's projected mask is grown by (stray light, calibration)
  float ir_change_ratio = 0.25f;   // a cell's IR changed when |IR / IR_ref − 1| exceeds this (dimensionless;
                                   //   IR noise is ≈ 1 %, a printed page's ink changes it by ≈ 90 %)
  float block = 0.016f;            // metres: side of the square blocks in which changed cells are counted
  float block_share = 0.05f;       // 0..1: share of a block's seen cells that must change to mark it stale
};

struct CacheStats {
  int refreshed = 0;        // cells taken fresh from the colour camera this update
  int kept = 0;             // projected cells whose cached colour was kept
  int changed = 0;          // projected cells whose IR changed markedly this update
  int stale = 0;            // cells stale after this update (IR stand-in until a clean look)
  int newly_stale = 0;      // of those, turned stale in this update
};

class ProjectabilityCache {
 public:
  explicit ProjectabilityCache(const ProjectabilityCacheConfig& cfg = {}) : cfg_(cfg) {}

  // `fresh`: this frame's table map; `projected`: 255 where the projector shows content, in the
  // map's cells (empty = nothing projected); `user_mask` as for compute_projectability. The grid
  // must stay the same between updates (a new grid restarts the cache). Throws InputError for
  // sizes that do not match the map's grid.
  const ProjectabilityMap& update(const TableMap& fresh, const cv::Mat1b& projected, const cv::Mat1b& user_mask = {});

  const ProjectabilityMap& map() const { return map_; }
  const TableMap& merged() const { return merged_; }  // the map P was computed from
  const cv::Mat1b& stale() const { return stale_; }   // 255: changed under projection, not yet seen clean
  const CacheStats& stats() const { return stats_; }
  bool empty() const { return merged_.color.empty(); }
  void reset();

 private:
  ProjectabilityCacheConfig cfg_;
  TableMap merged_;
  cv::Mat3b clean_color_;  // colour at the last clean (unprojected) look
  cv::Mat1f clean_ir_;     // IR at that look
  cv::Mat1b clean_;        // 255 where a clean look exists
  cv::Mat1b stale_;
  cv::Mat1b changed_;      // scratch
  ProjectabilityMap map_;
  CacheStats stats_;
};

// Which table-map cells a projector image lights (for a caller that has no mask of its own, and
// for tests): cell centres at table height (or at `height` when given, NaN = 0) projected into the
// projector, lit where the image's brightest channel there exceeds `threshold`. 255 = lit.
cv::Mat1b projector_footprint(const TableGrid& grid, const CameraModel& projector, const Pose& T_table_projector,
                              const ColorImage& image, int threshold = 8, const cv::Mat1f& height = {});

}  // namespace flowput::surface
