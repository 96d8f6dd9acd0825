// flowput models: write the shipped shapes as PLY files (the models the scenarios use).
#include <cstdio>
#include <filesystem>

#include "cli/commands.hpp"
#include "io/mesh_io.hpp"
#include "sim/shapes.hpp"

namespace flowput::cli {

int run_models(const std::vector<std::string>& args) {
  std::string out;
  std::string unit = "m";
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--out" && i + 1 < args.size()) out = args[++i];
    else if (args[i] == "--unit" && i + 1 < args.size()) unit = args[++i];
    else throw UsageError("usage: flowput models --out DIR [--unit m|mm]");
  }
  if (out.empty()) throw UsageError("usage: flowput models --out DIR [--unit m|mm]");
  const LengthUnit u = parse_length_unit(unit);
  std::filesystem::create_directories(out);
  for (const auto& name : sim::shape_names()) {
    const TriangleMesh m = sim::make_shape(name);
    const Eigen::Vector3f size = m.bounds().size() * 100;
    const std::string path = (std::filesystem::path(out) / (name + ".ply")).string();
    save_ply(path, m, u);
    std::printf("%-14s %6zu triangles  %5.1f x %5.1f x %5.1f cm  -> %s\n", name.c_str(), m.num_triangles(), size.x(), size.y(),
                size.z(), path.c_str());
  }
  return 0;
}

FLOWPUT_COMMAND(models, "models", "models --out DIR [--unit m|mm]", "write the shipped shapes as PLY files", 30, run_models);

}  // namespace flowput::cli
