#pragma once
// The table as a user's run knows it: perception's per-pixel table model learned from a scene's
// own first frames (objects standing there from the start are filled in), starting from the
// recorded table pose and refining it, as Perception does in `flowput serve` and `track`. For the
// surface tests, so that a map is built above the table as modelled, not above the simulator's
// true plane.
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "perception/table_model.hpp"
#include "sim/simulator.hpp"

namespace flowput::surface::testing {

struct LearnedTable {
  perception::TableModel model;
  Pose T_table_camera;  // the pose the model refined (its heights() are above this plane)
};

// Frames first .. first + n − 1 of `sim`. Throws std::runtime_error when no table was modelled.
inline LearnedTable learn_table(const sim::Simulator& sim, int n = 10, int first = 0) {
  std::vector<DepthImage> frames;
  for (int k = first; k < first + n; ++k) frames.push_back(sim.frame(k).depth);
  LearnedTable t{perception::TableModel(sim.depth_camera()), sim.T_table_camera()};
  // Oracle, named: the learning starts from the true pose, standing in for a calibration's
  // (TableModel::learn refines it from the frames; on real_desk that is 3.9 mm off the plane).
  std::optional<Pose> T = sim.T_table_camera();
  t.model.learn(frames, T);
  if (!t.model.status().ok || !T) throw std::runtime_error("no table model: " + t.model.status().message);
  t.T_table_camera = *T;
  return t;
}

}  // namespace flowput::surface::testing
