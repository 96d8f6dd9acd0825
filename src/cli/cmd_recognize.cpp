// flowput recognize: the known models in a single cloud or frame (perception/scene_recognition.hpp).
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "cli/commands.hpp"
#include "core/depth_cloud.hpp"
#include "core/error.hpp"
#include "io/bop_scene.hpp"
#include "io/cloud_io.hpp"
#include "io/mesh_io.hpp"
#include "io/surface_sampling.hpp"
#include "perception/cloud_model.hpp"
#include "perception/recognition_pose6.hpp"
#include "perception/scene_recognition.hpp"
#ifdef FLOWPUT_HAVE_PCD
#include "io/pcd_io.hpp"
#endif

namespace flowput::cli {

namespace {

const char* kUsage =
    "usage: flowput recognize --scene SCENE --model NAME=FILE[:unit] ... [--up NAME=X,Y,Z|scene|rest|search] [--noise-mm S]\n"
    "                         [--out result.json]\n"
    "Finds the models in one frame and prints, as JSON, each found object's model, T_camera_object\n"
    "(4x4 row-major, metres, the model file's frame in the camera frame) and score, and why every\n"
    "other cluster was not recognised.\n"
    "  --scene SCENE  a PCD (organised or not) or PLY point cloud in the camera frame (metres), or\n"
    "                 DIR:FRAME, frame FRAME (index) of the BOP scene in DIR\n"
    "  --model        a mesh (PLY, STL, OBJ) or a point cloud (PCD, PLY without faces); unit m (default),\n"
    "                 cm, mm or inch. Clouds without normals get them estimated (16 neighbours).\n"
    "  --up NAME=...  the model's up direction in its file (default 0,0,1: FlowPut's convention, base\n"
    "                 on the table). 'scene' means the model is in this scene's camera frame (its\n"
    "                 points were cut from this capture or one from the same camera pose): up is the\n"
    "                 table's normal. 'rest' means it is in FlowPut's resting frame already (z up, base on\n"
    "                 z = 0, e.g. written by flowput scan): used as it is. 'search' means the up is\n"
    "                 unknown (a scan or a one-view cloud in a frame of its own): the model is rested\n"
    "                 on each candidate face (± its principal axes, ± its large planar faces' normals),\n"
    "                 aligned in x, y, yaw and then in 6 DoF, and scored as a partial model\n"
    "                 (perception/recognition_pose6.hpp); tried on the clusters no other model took.\n"
    "  --noise-mm S   the depth noise sigma at the working depth; default: the table fit's RMS residual\n"
    "The table (or floor) plane is fitted to the frame unless the BOP scene stores it; thresholds\n"
    "are derived from the intrinsics and the noise (perception/sensor_scale.hpp).\n";

std::vector<float> row_major(const Pose& T) {
  std::vector<float> m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m.push_back(T.matrix()(r, c));
  return m;
}

struct ModelSpec {
  std::string name, file, unit = "m";
  std::string up = "0,0,1";
};

std::string lower_ext(const std::string& f) {
  std::string e = std::filesystem::path(f).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

PointSet load_cloud_file(const std::string& file, LengthUnit unit, bool& is_mesh_ply) {
  is_mesh_ply = false;
  const std::string ext = lower_ext(file);
  if (ext == ".pcd") {
#ifdef FLOWPUT_HAVE_PCD
    PointSet p = load_pcd(file);
    const float s = static_cast<float>(metres_per_unit(unit));
    for (auto& q : p.points) q *= s;
    return p;
#else
    throw InputError(file, "this flowput was built without PCL, so it cannot read PCD files");
#endif
  }
  if (ext == ".ply") {
    PlyCloud c = load_ply_cloud(file, unit);
    is_mesh_ply = c.faces > 0;
    return std::move(c.points);
  }
  throw InputError(file, "not a point cloud (.pcd or .ply)");
}

Eigen::Vector3f parse_up(const std::string& text, const std::string& name) {
  std::stringstream s(text);
  Eigen::Vector3f v;
  char c1 = 0, c2 = 0;
  s >> v.x() >> c1 >> v.y() >> c2 >> v.z();
  if (!s || c1 != ',' || c2 != ',' || !(v.norm() > 0))
    throw UsageError("--up " + name + "=" + text + ": expected X,Y,Z, 'scene', 'rest' or 'search'");
  return v;
}

}  // namespace

int run_recognize(const std::vector<std::string>& args) {
  std::string scene_arg, out, noise;
  std::vector<ModelSpec> models;
  std::map<std::string, std::string> ups;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--scene") scene_arg = flag_value(args, i);
    else if (a == "--model") {
      const std::string& m = flag_value(args, i);
      const auto eq = m.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == m.size()) throw UsageError("--model expects NAME=FILE[:unit], got '" + m + "'");
      ModelSpec s{m.substr(0, eq), m.substr(eq + 1)};
      const auto colon = s.file.rfind(':');
      if (colon != std::string::npos && s.file.find('/', colon) == std::string::npos) {
        s.unit = s.file.substr(colon + 1);
        s.file = s.file.substr(0, colon);
      }
      models.push_back(s);
    } else if (a == "--up") {
      const std::string& u = flag_value(args, i);
      const auto eq = u.find('=');
      if (eq == std::string::npos || eq == 0)
        throw UsageError("--up expects NAME=X,Y,Z, NAME=scene, NAME=rest or NAME=search, got '" + u + "'");
      ups[u.substr(0, eq)] = u.substr(eq + 1);
    } else if (a == "--noise-mm") noise = flag_value(args, i);
    else if (a == "--out") out = flag_value(args, i);
    else if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    } else throw UsageError("unexpected argument " + a + "\n" + kUsage);
  }
  if (scene_arg.empty()) throw UsageError(std::string("--scene is required\n") + kUsage);
  if (models.empty()) throw UsageError(std::string("at least one --model is required\n") + kUsage);
  for (auto& m : models)
    if (ups.count(m.name)) m.up = ups[m.name], ups.erase(m.name);
  if (!ups.empty()) throw UsageError("--up names a model that no --model gives: " + ups.begin()->first);

  // The scene → a CloudFrame.
  perception::CloudFrame frame;
  perception::SceneSetupConfig setup_cfg;
  const auto colon = scene_arg.rfind(':');
  const bool is_bop = colon != std::string::npos && std::filesystem::is_directory(scene_arg.substr(0, colon));
  if (is_bop) {
    const BopScene scene = BopScene::open(scene_arg.substr(0, colon));
    const int index = parse_int(scene_arg.substr(colon + 1), "--scene DIR:FRAME", 0, static_cast<long long>(scene.num_frames()) - 1);
    const BopFrame f = scene.read_frame(static_cast<size_t>(index));
    PointSet organised;
    organised.width = f.depth.width, organised.height = f.depth.height;
    const auto rays = pixel_rays(f.camera);
    organised.points.resize(f.depth.size(), Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
    for (size_t k = 0; k < f.depth.size(); ++k)
      if (f.depth.data[k] > 0) organised.points[k] = rays[k] * f.depth.data[k];
    frame = perception::frame_from_cloud(organised);
    frame.camera = f.camera;  // the scene's own intrinsics (with their distortion), not a refit
    if (!scene.info().T_camera_table.isApprox(Pose::Identity())) setup_cfg.T_camera_table = scene.info().T_camera_table;
  } else {
    bool mesh_ply = false;
    const PointSet cloud = load_cloud_file(scene_arg, LengthUnit::m, mesh_ply);
    if (mesh_ply) throw InputError(scene_arg, "a mesh (the PLY has faces), not a captured cloud");
    try {
      frame = perception::frame_from_cloud(cloud);
    } catch (const std::invalid_argument& e) {
      throw InputError(scene_arg, e.what());
    }
  }
  if (!noise.empty()) {
    try {
      setup_cfg.noise_sigma_m = std::stof(noise) * 1e-3f;
    } catch (const std::exception&) {
      throw UsageError("--noise-mm expects a number, got '" + noise + "'");
    }
  }
  const perception::SceneSetup setup = perception::prepare_scene(frame, setup_cfg);
  if (!setup.ok) throw InputError(scene_arg, setup.reason);

  // The models, each in its resting frame (z up, base on z = 0) with T_rest_file kept to report
  // poses in the file's own frame.
  perception::ModelDatabase db(setup.top_view);
  std::vector<Pose> T_rest_file;
  // Models whose up is unknown ('search'): not in the planar database, searched in 6 DoF.
  const perception::UnknownUpConfig search_cfg = perception::scaled_unknown_up_config(setup);
  std::vector<perception::UnknownUpModel> searched;
  for (const auto& m : models) {
    const LengthUnit unit = parse_length_unit(m.unit);
    const std::string ext = lower_ext(m.file);
    if (m.up == "search") {
      bool is_mesh = false;
      PointSet cloud;
      if (ext == ".pcd" || ext == ".ply") cloud = load_cloud_file(m.file, unit, is_mesh);
      try {
        if (is_mesh || (ext != ".pcd" && ext != ".ply")) {
          // A mesh: its surface samples with their outward normals.
          SurfaceSamplingConfig ss;
          ss.spacing = search_cfg.model_spacing;
          cloud = sample_surface(load_mesh(m.file, {unit}), ss);
        } else if (cloud.normals.size() != cloud.points.size()) {
          perception::estimate_normals(cloud);  // its camera unknown: away from the centroid
        }
        searched.emplace_back(m.name, cloud, search_cfg);
      } catch (const std::invalid_argument& e) {
        throw InputError(m.file, e.what());
      }
      continue;
    }
    const bool scene_up = m.up == "scene";
    // "rest": the file is in FlowPut's resting frame already (z up, base on z = 0), as flowput
    // scan writes it; its base is open, so re-seating its lowest point would sink it.
    const bool rest = m.up == "rest";
    const Eigen::Vector3f up = scene_up ? Eigen::Vector3f(setup.T_camera_table.linear().col(2)) : rest ? Eigen::Vector3f::UnitZ() : parse_up(m.up, m.name);
    bool mesh_ply = false;
    PointSet cloud;
    std::optional<TriangleMesh> mesh;
    if (ext == ".pcd" || ext == ".ply") {
      cloud = load_cloud_file(m.file, unit, mesh_ply);
      if (mesh_ply) mesh = load_mesh(m.file, {unit});
    } else {
      mesh = load_mesh(m.file, {unit});
    }
    try {
      if (mesh) {
        const Pose T = perception::resting_frame(mesh->vertices, up);
        for (auto& v : mesh->vertices) v = T * v;
        db.add(perception::ObjectModel(m.name, std::move(*mesh)));
        T_rest_file.push_back(T);
      } else {
        perception::CloudModelConfig cc;
        if (scene_up) cc.normals.viewpoint = Eigen::Vector3f::Zero();  // a capture: normals face the camera
        if (cloud.normals.size() != cloud.points.size()) perception::estimate_normals(cloud, cc.normals);
        const Pose T = rest ? Pose::Identity() : perception::resting_frame(cloud.points, up);
        db.add(perception::model_from_cloud(m.name, transformed(cloud, T), cc));
        T_rest_file.push_back(T);
      }
    } catch (const std::invalid_argument& e) {
      throw InputError(m.file, e.what());
    }
  }

  const perception::SceneRecognition rec = perception::recognize_scene(frame, setup, db);
  std::vector<perception::UnknownUpObject> search_results;
  const auto t_search = std::chrono::steady_clock::now();
  if (!searched.empty()) search_results = perception::recognize_scene_unknown_up(rec, setup, searched, search_cfg);
  const double search_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_search).count();
  std::map<int, const perception::UnknownUpObject*> by_cluster;
  for (const auto& u : search_results) by_cluster[u.cluster] = &u;
  nlohmann::json j;
  j["scene"] = scene_arg;
  j["camera"] = {{"width", frame.camera.width}, {"height", frame.camera.height}, {"fx", frame.camera.fx}, {"fy", frame.camera.fy},
                 {"cx", frame.camera.cx}, {"cy", frame.camera.cy}, {"virtual", frame.virtual_camera}};
  j["table"] = {{"T_camera_table", row_major(setup.T_camera_table)}, {"rms_m", setup.plane.rms}, {"inlier_share", setup.plane.inlier_share}};
  j["scale"] = {{"depth_m", setup.scale.depth_m}, {"pixel_m", setup.scale.pixel_m}, {"noise_sigma_m", setup.scale.noise_sigma_m},
                {"height_threshold_m", setup.preprocess.height_threshold}, {"max_mean_distance_m", setup.recognition.max_mean_distance}};
  j["objects"] = nlohmann::json::array();
  j["not_recognised"] = nlohmann::json::array();
  for (const auto& o : rec.clusters) {
    const auto& c = rec.pre.clusters[static_cast<size_t>(o.cluster)];
    const Eigen::Vector3f centre = setup.T_camera_table * c.bounds_table.center();
    if (o.recognition.found) {
      const auto mi = static_cast<size_t>(o.recognition.model);
      j["objects"].push_back({{"model", db.model(mi).name()},
                              {"T_camera_object", row_major(o.T_camera_object * T_rest_file[mi])},
                              {"score_m", o.recognition.score},
                              {"coverage", o.recognition.coverage},
                              {"ambiguous", o.recognition.ambiguous},
                              {"cluster_points", c.points_table.size()}});
    } else if (const auto it = by_cluster.find(o.cluster); it != by_cluster.end() && it->second->result.found) {
      const perception::UnknownUpObject& u = *it->second;
      j["objects"].push_back({{"model", searched[static_cast<size_t>(u.model)].name()},
                              {"T_camera_object", row_major(u.T_camera_file)},
                              {"score_m", u.result.score},
                              {"coverage", u.result.coverage},
                              {"overlap", u.result.overlap},
                              {"up", "search"},
                              {"cluster_points", c.points_table.size()}});
    } else {
      std::string reason = o.recognition.reason;
      if (it != by_cluster.end()) reason = (db.size() ? reason + "; " : std::string()) + it->second->result.reason;
      j["not_recognised"].push_back({{"cluster_points", c.points_table.size()},
                                     {"centre_camera", {centre.x(), centre.y(), centre.z()}},
                                     {"reason", reason}});
    }
  }
  j["timings_ms"] = {{"preprocess", rec.preprocess_ms}, {"recognition", rec.recognition_ms}, {"search", search_ms}};
  const std::string text = j.dump(2);
  if (out.empty()) {
    std::printf("%s\n", text.c_str());
  } else {
    std::ofstream f(out);
    if (!f || !(f << text << '\n')) throw InputError(out, "cannot write the result file");
  }
  return 0;
}

FLOWPUT_COMMAND(recognize, "recognize", "recognize --scene FILE|DIR:FRAME --model NAME=FILE[:unit] ... [--out F]",
                "find known models in one cloud or frame", 42, run_recognize);

}  // namespace flowput::cli
