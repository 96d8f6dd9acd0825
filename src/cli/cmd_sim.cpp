// flowput sim: run a scenario on the simulated table and write it as a BOP scene.
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "cli/commands.hpp"
#include "cli/progress.hpp"
#include "io/bop_scene.hpp"
#include "io/mesh_io.hpp"
#include "sim/shapes.hpp"
#include "sim/simulator.hpp"
#ifdef FLOWPUT_HAVE_TOUCH
#include <fstream>
#include <sstream>

#include "core/error.hpp"
#include "touch/touch_regions.hpp"
#endif

namespace flowput::cli {

namespace {
const char* kSimUsage =
    "usage: flowput sim SCENARIO --out DIR [--frames N] [--seed S] [--set key=value ...]\n"
    "       flowput sim --list\n"
    "Runs SCENARIO (a shipped name or a YAML file) on the simulated table and writes a BOP scene\n"
    "(depth/, rgb/, ir/, ground truth) to DIR. --set changes one scenario value, e.g.\n"
    "--set occluders[0].share=0.3 or --set objects[0].path.speed=0.25 (docs/SCENARIOS.md).\n";
}

int run_sim(const std::vector<std::string>& args) {
  std::string scenario_name, out;
  int frames = -1;
  long long seed = -1;
  std::vector<std::string> overrides;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--list") {
      std::printf("Shipped scenarios (%s):\n", sim::scenario_dir().c_str());
      for (const auto& n : sim::shipped_scenarios()) {
        const sim::Scenario s = sim::load_scenario(sim::resolve_scenario(n));
        std::printf("  %-22s %4d frames  %s\n", n.c_str(), s.frames, s.description.c_str());
      }
      std::printf("Shipped shapes: ");
      for (const auto& n : sim::shape_names()) std::printf("%s ", n.c_str());
      std::printf("\n");
      return 0;
    } else if (a == "--out") {
      out = flag_value(args, i);
    } else if (a == "--set") {
      overrides.push_back(flag_value(args, i));
    } else if (a == "--frames") {
      frames = parse_int(flag_value(args, i), "--frames", 1, 1000000);
    } else if (a == "--seed") {
      seed = parse_int(flag_value(args, i), "--seed", 0, 2147483647);
    } else if (a == "-h" || a == "--help") {
      std::fputs(kSimUsage, stdout);
      return 0;
    } else if (!a.empty() && a[0] == '-') {
      throw UsageError("unknown option " + a + "\n" + kSimUsage);
    } else if (scenario_name.empty()) {
      scenario_name = a;
    } else {
      throw UsageError("unexpected argument " + a + "\n" + kSimUsage);
    }
  }
  if (scenario_name.empty() || out.empty()) throw UsageError(kSimUsage);
  sim::Scenario scenario = sim::load_scenario(sim::resolve_scenario(scenario_name), overrides);
  if (frames > 0) scenario.frames = frames;
  if (seed >= 0) scenario.seed = static_cast<std::uint64_t>(seed);
  sim::Simulator simulator(scenario);
#ifdef FLOWPUT_HAVE_TOUCH
  // Region names in the contact ground truth, from the objects' touch-region files (docs/TOUCH.md).
  for (size_t k = 0; k < scenario.objects.size(); ++k) {
    const std::filesystem::path file = sim::region_file(scenario, k);
    if (file.empty()) continue;
    std::ifstream in(file);
    if (!in) throw InputError(file.string(), "cannot read the touch-region file of object '" + scenario.objects[k].name + "'");
    std::ostringstream text;
    text << in.rdbuf();
    const touch::RegionSet regions = touch::parse_regions(text.str(), file.string());
    simulator.set_region_namer(k, [regions](const Eigen::Vector3f& p, int triangle) { return regions.region_at(p, -1, triangle); });
  }
#endif

  const std::filesystem::path dir(out);
  BopSceneWriter writer(dir, simulator.scene_info());
  // The models beside the scene, in millimetres as BOP keeps them.
  std::filesystem::create_directories(dir / "models");
  for (const auto& m : simulator.scene_info().objects)
    save_ply((dir / m.model_file).string(), simulator.object_models()[static_cast<size_t>(m.obj_id - 1)], LengthUnit::mm);
  Progress progress("sim " + scenario.name, static_cast<size_t>(scenario.frames));
  BopFrame frame;
  for (int i = 0; i < scenario.frames; ++i) {
    simulator.frame(i, frame);
    writer.write(frame);
    progress.update(static_cast<size_t>(i + 1));
  }
  writer.finish();
  std::printf("wrote %d frames of '%s' (seed %llu) to %s\n", scenario.frames, scenario.name.c_str(),
              static_cast<unsigned long long>(scenario.seed), dir.c_str());
  return 0;
}

FLOWPUT_COMMAND(sim, "sim", "sim SCENARIO --out DIR [--frames N] [--seed S] | sim --list",
                "simulate a scenario, write a BOP scene; list scenarios and shapes", 10, run_sim);

}  // namespace flowput::cli
