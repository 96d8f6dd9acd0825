#include "cli/scene_input.hpp"

#include <cctype>
#include <filesystem>

#include "cli/commands.hpp"
#include "core/depth_cloud.hpp"
#include "core/error.hpp"
#include "io/cloud_io.hpp"
#include "io/mesh_io.hpp"
#include "perception/cloud_model.hpp"
#include "perception/table_plane.hpp"

namespace flowput::cli {

ModelArg parse_model_arg(const std::string& a) {
  const auto eq = a.find('=');
  if (eq == std::string::npos || eq == 0) throw UsageError("--model expects NAME=FILE[:unit], got '" + a + "'");
  ModelArg m{a.substr(0, eq), a.substr(eq + 1)};
  const auto colon = m.file.rfind(':');
  if (colon != std::string::npos && m.file.find('/', colon) == std::string::npos) {
    m.unit = m.file.substr(colon + 1);
    m.file = m.file.substr(0, colon);
  }
  return m;
}

perception::ModelDatabase load_models(std::vector<ModelArg> models, const BopScene& scene) {
  if (models.empty())
    for (const auto& m : scene.info().objects)
      if (!m.model_file.empty()) models.push_back({m.name.empty() ? "obj_" + std::to_string(m.obj_id) : m.name, (scene.dir() / m.model_file).string(), "mm"});
  if (models.empty()) throw UsageError("the scene names no models: give them with --model NAME=FILE[:unit]");
  perception::ModelDatabase db;
  for (const auto& m : models) {
    if (db.find(m.name) >= 0) continue;
    MeshLoadOptions opt;
    opt.unit = parse_length_unit(m.unit);
    // A PLY without faces is a point cloud (a scan, flowput scan): in its resting frame already.
    std::string ext = std::filesystem::path(m.file).extension().string();
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (ext == ".ply") {
      PlyCloud cloud = load_ply_cloud(m.file, opt.unit);
      if (cloud.faces == 0) {
        try {
          db.add(perception::model_from_cloud(m.name, std::move(cloud.points)));
        } catch (const std::invalid_argument& e) {
          throw InputError(m.file, e.what());
        }
        continue;
      }
    }
    db.add(perception::ObjectModel(m.name, load_mesh(m.file, opt)));
  }
  return db;
}

std::optional<Pose> recorded_camera_table(const BopScene& scene) {
  if (scene.info().T_camera_table.isApprox(Pose::Identity())) return std::nullopt;  // identity: not recorded
  return scene.info().T_camera_table;
}

Pose camera_table(const BopScene& scene) {
  if (const std::optional<Pose> T = recorded_camera_table(scene)) return *T;
  const BopFrame f = scene.read_frame(0);
  const perception::TablePlaneFit fit = perception::fit_table_plane(depth_to_points(f.depth, f.camera), {});
  if (!fit.ok) throw InputError(scene.dir().string(), "no table plane in the scene file and none found in frame 0: " + fit.reason);
  return fit.T_camera_table;
}

}  // namespace flowput::cli
