// Prints every FrameResult of the perception path over N frames of a scenario, floats in hex
// (%a: every bit), one line per object and body: for comparing two builds' results exactly
// (`diff` the outputs) after a change meant to keep them identical. Timings are left out.
//   pipeline_dump_bench SCENARIO FRAMES [FIRST]
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "perception/pipeline.hpp"
#include "sim/scenario.hpp"
#include "sim/simulator.hpp"

int main(int argc, char** argv) {
  if (argc < 3 || argc > 4) {
    std::fprintf(stderr, "usage: pipeline_dump_bench SCENARIO FRAMES [FIRST]\n");
    return 2;
  }
  using namespace flowput;
  const sim::Simulator sim(sim::load_scenario(sim::resolve_scenario(argv[1])));
  perception::ModelDatabase db;
  for (size_t k = 0; k < sim.object_models().size(); ++k)
    db.add(perception::ObjectModel(sim.scenario().objects[k].name, sim.object_models()[k]));
  perception::Perception p(db, sim.depth_camera(), sim.T_table_camera());
  const int n = std::atoi(argv[2]), first = argc > 3 ? std::atoi(argv[3]) : 0;
  BopFrame f;
  for (int i = first; i < first + n; ++i) {
    sim.frame(i, f);
    const perception::FrameResult r = p.process(f.depth, f.timestamp_s);
    std::printf("frame %d t %a clusters %d attempts %d objects %zu bodies %zu\n", i, r.time_s, r.clusters, r.recognition_attempts,
                r.objects.size(), r.bodies.size());
    for (const auto& o : r.objects) {
      std::printf("  object %d %s %s conf %a moving %d ambiguous %d held %d T", o.id, o.model_name.c_str(), perception::to_string(o.status),
                  o.confidence, o.moving, o.ambiguous, o.held);
      const Eigen::Matrix4f& M = o.T_table_object.matrix();
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 4; ++b) std::printf(" %a", M(a, b));
      std::printf("\n");
    }
    for (const auto& b : r.bodies) {
      unsigned long long h = 1469598103934665603ull;  // FNV-1a over the pixels and points
      for (int px : b.pixels) h = (h ^ static_cast<unsigned>(px)) * 1099511628211ull;
      for (const auto& q : b.points_table)
        for (int a = 0; a < 3; ++a) {
          unsigned u;
          const float v = q[a];
          std::memcpy(&u, &v, sizeof u);
          h = (h ^ u) * 1099511628211ull;
        }
      std::printf("  body %zu pixels hash %016llx bounds %a %a %a %a %a %a border %d\n", b.pixels.size(), h, b.bounds_table.min.x(),
                  b.bounds_table.min.y(), b.bounds_table.min.z(), b.bounds_table.max.x(), b.bounds_table.max.y(), b.bounds_table.max.z(),
                  b.touches_border);
    }
  }
  return 0;
}
