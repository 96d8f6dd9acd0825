#pragma once
// The height map the lines of sight are computed from, held against the depth camera's noise
// (a dead-band): a cell keeps its height until a measurement differs from the held one by more
// than `sigmas` times the depth noise σ at that cell's range from the camera, in the same
// direction as at least `support` of its eight neighbours. A still scene then changes almost no
// cell from frame to frame, so HiddenMask (layout/sight.hpp) redraws only the few shadows that
// changed instead of the whole mask; an object that moves changes every cell it left and entered
// in the frame it moved (its height jumps by far more than the band, over a patch of cells).
//
// Why the neighbours: beside σ, a time-of-flight camera's depth edges have flying pixels (a
// mixed depth, a new one every frame) and an object's outline moves across cell boundaries with
// the noise; both change lone cells or thin lines along an outline, never a patch.
//
// Frames and units: surface::TableGrid images, metres above the table (table frame z). A NaN
// measurement (not seen) is the table (height 0), as in hidden_from, so the held map has no NaN.
// Not thread safe (one per worker); pure computation otherwise.
#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <functional>

#include "surface/table_grid.hpp"

namespace flowput::layout {

struct HeightHoldConfig {
  // A measurement beyond this many σ of the held height changes it: the difference of two
  // samples of one surface has a σ of √2·σ, so 4 σ is 2.8 of its σ (0.5 % of still cells beyond
  // it, before the neighbours' test). Dimensionless.
  float sigmas = 4.0f;
  // Metres: the band is at least this wide: two of the sensor's 1 mm depth steps (two
  // quantised samples of a still surface differ by a step even where σ is small).
  float min_band = 0.002f;
  // Of the eight neighbours, at least this many must be beyond the band in the same direction
  // (a moved object's cells: a patch; a flying pixel: alone; an outline's jitter: a line of
  // two neighbours). 0: every cell on its own. Cells.
  int support = 3;
};

// σ of the depth noise (metres) of every cell of `grid`, at its range from the camera centre
// `camera` (table frame, metres) on the table plane, by `sigma_at_range` (metres → metres; e.g.
// touch::DepthSigmaTable, or sim::axial_sigma for the simulator's camera).
cv::Mat1f range_sigma(const surface::TableGrid& grid, const Eigen::Vector3f& camera, const std::function<float(float)>& sigma_at_range);

class HeldHeights {
 public:
  explicit HeldHeights(const HeightHoldConfig& cfg = {}) : cfg_(cfg) {}
  // The held map after `measured` (NaN = table); `sigma` is range_sigma's for the same grid.
  // The first map, or one of another size, or a new σ map, is taken whole. Throws InputError when
  // the sizes of `measured` and `sigma` differ.
  const cv::Mat1f& update(const cv::Mat1f& measured, const cv::Mat1f& sigma);
  const cv::Mat1f& held() const { return held_; }
  // Forget the held map (the next update takes its measurement whole).
  void reset() { held_.release(); }
  // What the last update did: cells whose held height changed, of them those at least
  // `tall` high before or after (the columns whose shadow may have changed, HiddenMask's unit),
  // and whether the map was taken whole.
  struct Stats {
    bool whole = false;
    int changed = 0;
    int changed_tall = 0;
  };
  const Stats& stats() const { return stats_; }
  // Height (metres) from which Stats::changed_tall counts a cell (SightConfig::min_height).
  void set_tall(float h) { tall_ = h; }

 private:
  HeightHoldConfig cfg_;
  float tall_ = 0.003f;
  cv::Mat1f held_;
  cv::Mat1f sigma_;    // the σ map of the held map (a new one takes the map whole)
  cv::Mat1b beyond_;   // per cell: 0 within the band, 1 above, 2 below
  Stats stats_;
};

}  // namespace flowput::layout
