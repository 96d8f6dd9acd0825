// Runs the perception path over N frames of a scenario, for instruction counting under valgrind's
// callgrind: `valgrind --tool=callgrind --toggle-collect='*Perception::process*'
// bench/pipeline_count_bench cluttered_table 20` counts only Perception::process, so the
// simulator's cost of making the frames is left out. Frame 0 recognises; the others track.
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "perception/pipeline.hpp"
#include "sim/scenario.hpp"
#include "sim/simulator.hpp"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: pipeline_count_bench SCENARIO FRAMES\n");
    return 2;
  }
  using namespace flowput;
  const sim::Simulator sim(sim::load_scenario(sim::resolve_scenario(argv[1])));
  perception::ModelDatabase db;
  for (size_t k = 0; k < sim.object_models().size(); ++k)
    db.add(perception::ObjectModel(sim.scenario().objects[k].name, sim.object_models()[k]));
  perception::Perception p(db, sim.depth_camera(), sim.T_table_camera());
  const int n = std::atoi(argv[2]);
  std::vector<BopFrame> frames(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) sim.frame(i, frames[static_cast<size_t>(i)]);
  size_t objects = 0;
  for (int i = 0; i < n; ++i) objects += p.process(frames[static_cast<size_t>(i)].depth, i / 30.0).objects.size();
  std::printf("%zu object results over %d frames\n", objects, n);
  return 0;
}
