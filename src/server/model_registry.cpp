#include "server/model_registry.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/mesh_io.hpp"
#include "server/request_error.hpp"

namespace flowput::server {

namespace fs = std::filesystem;
using Code = RequestError::Code;

namespace {

constexpr int kStateVersion = 1;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

fs::path models_dir(const fs::path& state) { return fs::path(state.string() + ".models"); }

// The mesh bytes into a private temporary file with the right extension (load_mesh reads files).
struct TempFile {
  fs::path path;
  TempFile(const std::string& bytes, const std::string& ext) {
    std::random_device rd;
    path = fs::temp_directory_path() / ("flowput_mesh_" + std::to_string(rd()) + std::to_string(rd()) + "." + ext);
    std::ofstream out(path, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw RequestError(Code::internal, "cannot write a temporary file for the mesh");
  }
  ~TempFile() {
    std::error_code ec;
    fs::remove(path, ec);
  }
};

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

}  // namespace

ModelRegistry::ModelRegistry(fs::path state_file, ModelLimits limits) : state_file_(std::move(state_file)), limits_(limits) {
  if (state_file_.empty() || !fs::exists(state_file_)) return;
  const std::string where = state_file_.string();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_file(state_file_));
    // Integers checked as integers before get<int>() (a float beyond int is undefined there).
    const nlohmann::json& version = j.at("format_version");
    if (!version.is_number_integer() || version.get<long long>() != kStateVersion)
      throw InputError(where, "state format_version " + version.dump() + ", this server reads " + std::to_string(kStateVersion));
    for (const auto& m : j.at("models")) {
      ModelRequest r;
      r.name = m.at("name").get<std::string>();
      r.unit = m.at("unit").get<std::string>();
      r.symmetric = m.at("symmetric").get<bool>();
      if (m.contains("regions")) r.regions_json = m.at("regions").dump();
      const std::string file = m.at("file").get<std::string>();
      r.mesh_path = (models_dir(state_file_) / file).string();
      LoadedModel lm;
      try {
        lm = load(r, where + ": model '" + r.name + "'");
      } catch (const RequestError& e) {
        throw InputError(where, "model '" + r.name + "' (" + r.mesh_path + ") no longer loads: " + e.what());
      }
      const nlohmann::json& id = m.at("id");
      if (!id.is_number_integer() || id.get<long long>() < 1 || id.get<long long>() > 1'000'000'000)
        throw InputError(where, "model '" + r.name + "': id " + id.dump() + " is not a whole number 1..10^9");
      lm.info.id = static_cast<int>(id.get<long long>());
      lm.info.source = m.at("source").get<std::string>();
      models_.push_back(lm.info);
      startup_.push_back(std::move(lm));
      files_.push_back(file);
      next_id_ = std::max(next_id_, models_.back().id + 1);
    }
    if (j.contains("viewers"))
      for (const auto& v : j.at("viewers")) {
        layout::Viewer viewer;
        viewer.name = v.at("name").get<std::string>();
        // Read as double: a number beyond float's range is undefined as a float; the caller's
        // checks (SceneState::set_viewers) bound the eye to metres about the table.
        const auto eye = v.at("eye").get<std::vector<double>>();
        if (eye.size() != 3 || std::any_of(eye.begin(), eye.end(), [](double x) { return !(std::abs(x) < 1e6); }))
          throw InputError(where, "viewer '" + viewer.name + "': eye must be [x, y, z] in metres");
        viewer.eye = {static_cast<float>(eye[0]), static_cast<float>(eye[1]), static_cast<float>(eye[2])};
        const std::string hand = v.at("hand").get<std::string>();
        if (hand != "right" && hand != "left") throw InputError(where, "viewer '" + viewer.name + "': hand must be right or left, got '" + hand + "'");
        viewer.hand = hand == "left" ? layout::Hand::left : layout::Hand::right;
        viewers_.push_back(viewer);
      }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(where, std::string("malformed state file: ") + e.what());
  }
}

std::vector<layout::Viewer> ModelRegistry::viewers() const {
  std::lock_guard lock(mutex_);
  return viewers_;
}

void ModelRegistry::set_viewers(const std::vector<layout::Viewer>& viewers) {
  std::lock_guard lock(mutex_);
  std::vector<layout::Viewer> before = std::move(viewers_);
  viewers_ = viewers;
  try {
    save_locked();
  } catch (const std::exception& e) {
    viewers_ = std::move(before);
    throw RequestError(Code::internal, std::string("the viewers: the state file cannot be written: ") + e.what());
  }
}

LoadedModel ModelRegistry::load(const ModelRequest& r, const std::string& where) const {
  LengthUnit unit;
  try {
    unit = parse_length_unit(r.unit);
  } catch (const InputError& e) {
    throw RequestError(Code::invalid_argument, e.what());
  }
  std::string path = r.mesh_path;
  std::unique_ptr<TempFile> temp;
  if (!r.mesh_data.empty()) {
    const std::string fmt = lower(r.format);
    if (fmt != "ply" && fmt != "stl" && fmt != "obj")
      throw RequestError(Code::invalid_argument, where + ": format must be ply, stl or obj with mesh_data, got '" + r.format + "'");
    temp = std::make_unique<TempFile>(r.mesh_data, fmt);
    path = temp->path.string();
  } else {
    std::error_code ec;
    const auto size = fs::file_size(path, ec);
    if (ec) throw RequestError(Code::invalid_argument, where + ": mesh_path " + path + " cannot be read: " + ec.message());
    if (size > limits_.max_mesh_bytes)
      throw RequestError(Code::invalid_argument, where + ": mesh file " + path + " has " + std::to_string(size) + " bytes, the limit is " +
                                                     std::to_string(limits_.max_mesh_bytes));
  }
  TriangleMesh mesh;
  try {
    mesh = load_mesh(path, {unit});
  } catch (const InputError& e) {
    // The loader names the temporary file; the client knows it as its bytes.
    std::string what = e.what();
    if (temp) {
      const auto at = what.find(path);
      if (at != std::string::npos) what.replace(at, path.size(), "mesh_data");
    }
    throw RequestError(Code::invalid_argument, where + ": the mesh does not load: " + what);
  }
  if (mesh.num_triangles() > limits_.max_triangles)
    throw RequestError(Code::invalid_argument, where + ": " + std::to_string(mesh.num_triangles()) + " triangles, the limit is " +
                                                   std::to_string(limits_.max_triangles));
  const Aabb b = mesh.bounds();
  const float diag = b.size().norm();
  if (!(diag >= limits_.min_size && diag <= limits_.max_size)) {
    char buf[200];
    std::snprintf(buf, sizeof buf, ": the model is %.4f m across (bounding-box diagonal in %s); a tangible must be %.2f..%.2f m", diag,
                  r.unit.c_str(), limits_.min_size, limits_.max_size);
    throw RequestError(Code::invalid_argument, where + buf + (diag > limits_.max_size ? " (is the unit right? mm files need unit mm)" : ""));
  }
  LoadedModel lm;
  lm.info.name = r.name;
  lm.info.unit = to_string(unit);
  lm.info.symmetric = r.symmetric;
  lm.info.bounds = b;
  lm.info.triangles = mesh.num_triangles();
  lm.info.vertices = mesh.vertices.size();
  lm.info.source = r.mesh_data.empty() ? r.mesh_path : "bytes";
  try {
    lm.model = std::make_shared<perception::ObjectModel>(r.name, std::move(mesh));
  } catch (const std::invalid_argument& e) {
    throw RequestError(Code::invalid_argument, where + ": " + e.what());
  }
  lm.info.samples = lm.model->tracking().size();
  lm.info.regions = regions_of(r, lm.info.triangles, lm.info.samples, where);
  return lm;
}

touch::RegionSet ModelRegistry::regions_of(const ModelRequest& r, size_t triangles, size_t samples, const std::string& where) const {
  touch::RegionSet set;
  if (r.regions_json.size() > limits_.max_regions_json_bytes)
    throw RequestError(Code::invalid_argument, where + ": regions_json has " + std::to_string(r.regions_json.size()) + " bytes, the limit is " +
                                                   std::to_string(limits_.max_regions_json_bytes));
  if (!r.regions_json.empty()) {
    try {
      set = touch::parse_regions(r.regions_json, where + ": regions_json");
    } catch (const InputError& e) {
      throw RequestError(Code::invalid_argument, e.what());
    }
  }
  set.model = r.name;
  set.regions.insert(set.regions.end(), r.regions.begin(), r.regions.end());
  if (set.regions.size() > limits_.max_regions)
    throw RequestError(Code::invalid_argument, where + ": " + std::to_string(set.regions.size()) + " touch regions, the limit is " +
                                                   std::to_string(limits_.max_regions));
  for (size_t i = 0; i < set.regions.size(); ++i) {
    const touch::TouchRegion& region = set.regions[i];
    const std::string at = where + ": region #" + std::to_string(i + 1) + " '" + region.name + "'";
    if (region.name.empty() || region.name.size() > limits_.max_name_length)
      throw RequestError(Code::invalid_argument, at + ": a name must have 1.." + std::to_string(limits_.max_name_length) + " characters");
    for (size_t j = 0; j < i; ++j)
      if (set.regions[j].name == region.name) throw RequestError(Code::invalid_argument, at + ": the name is used twice in this model");
    if (region.triangles.empty() && region.samples.empty() && region.boxes.empty() && region.spheres.empty())
      throw RequestError(Code::invalid_argument, at + ": empty (give triangles, samples, boxes or spheres)");
    for (int k : region.triangles)
      if (k < 0 || static_cast<size_t>(k) >= triangles)
        throw RequestError(Code::invalid_argument, at + ": triangle " + std::to_string(k) + " does not exist (the mesh has " +
                                                       std::to_string(triangles) + " triangles)");
    for (int k : region.samples)
      if (k < 0 || static_cast<size_t>(k) >= samples)
        throw RequestError(Code::invalid_argument, at + ": sample " + std::to_string(k) + " does not exist (the model's 2 mm cloud has " +
                                                       std::to_string(samples) + " samples)");
    for (const Aabb& b : region.boxes)
      if (!b.min.allFinite() || !b.max.allFinite() || (b.min.array() > b.max.array()).any())
        throw RequestError(Code::invalid_argument, at + ": a box needs finite min <= max on every axis");
    for (const touch::RegionSphere& sp : region.spheres)
      if (!sp.center.allFinite() || !(sp.radius > 0) || !std::isfinite(sp.radius))
        throw RequestError(Code::invalid_argument, at + ": a sphere needs a finite centre and a radius > 0");
  }
  return set;
}

LoadedModel ModelRegistry::add(const ModelRequest& r) {
  const std::string where = "model '" + r.name + "'";
  if (r.name.empty() || r.name.size() > limits_.max_name_length)
    throw RequestError(Code::invalid_argument, "name must have 1.." + std::to_string(limits_.max_name_length) + " characters");
  for (char c : r.name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.'))
      throw RequestError(Code::invalid_argument, where + ": name may only hold A-Z a-z 0-9 _ . -");
  if (r.mesh_data.empty() == r.mesh_path.empty())
    throw RequestError(Code::invalid_argument, where + ": give exactly one of mesh_data and mesh_path");
  if (r.mesh_data.size() > limits_.max_mesh_bytes)
    throw RequestError(Code::invalid_argument, where + ": mesh_data has " + std::to_string(r.mesh_data.size()) + " bytes, the limit is " +
                                                   std::to_string(limits_.max_mesh_bytes));
  {
    std::lock_guard lock(mutex_);
    if (models_.size() >= limits_.max_models)
      throw RequestError(Code::resource_exhausted, "the server holds its maximum of " + std::to_string(limits_.max_models) + " models");
    for (const auto& m : models_)
      if (m.name == r.name) throw RequestError(Code::already_exists, where + " is already registered (id " + std::to_string(m.id) + ")");
  }
  LoadedModel lm = load(r, where);  // the expensive part, outside the lock
  std::lock_guard lock(mutex_);
  for (const auto& m : models_)  // registered meanwhile by another client
    if (m.name == r.name) throw RequestError(Code::already_exists, where + " is already registered (id " + std::to_string(m.id) + ")");
  lm.info.id = next_id_;
  std::string file;
  if (!state_file_.empty()) {
    const std::string ext = r.mesh_data.empty() ? lower(fs::path(r.mesh_path).extension().string()) : "." + lower(r.format);
    file = std::to_string(lm.info.id) + "_" + r.name + ext;
    std::error_code ec;
    fs::create_directories(models_dir(state_file_), ec);
    const fs::path dst = models_dir(state_file_) / file;
    try {
      write_file_atomically(dst, r.mesh_data.empty() ? read_file(r.mesh_path) : r.mesh_data);
    } catch (const InputError& e) {
      throw RequestError(Code::internal, where + ": cannot keep the mesh: " + e.what());
    }
  }
  models_.push_back(lm.info);
  files_.push_back(file);
  try {
    save_locked();
  } catch (const std::exception& e) {
    models_.pop_back();
    files_.pop_back();
    throw RequestError(Code::internal, where + ": the state file cannot be written: " + e.what());
  }
  ++next_id_;
  return lm;
}

ModelInfo ModelRegistry::set_regions(const std::string& name, const ModelRequest& regions) {
  const std::string where = "model '" + name + "'";
  std::lock_guard lock(mutex_);
  const auto it = std::find_if(models_.begin(), models_.end(), [&](const ModelInfo& m) { return m.name == name; });
  if (it == models_.end()) throw RequestError(Code::not_found, where + " is not registered (Models/ListModels has them)");
  ModelRequest named = regions;
  named.name = name;
  touch::RegionSet set = regions_of(named, it->triangles, it->samples, where);
  std::swap(it->regions, set);
  try {
    save_locked();
  } catch (const std::exception& e) {
    std::swap(it->regions, set);
    throw RequestError(Code::internal, where + ": the state file cannot be written: " + e.what());
  }
  return *it;
}

void ModelRegistry::save_locked() const {
  if (state_file_.empty()) return;
  nlohmann::json j;
  j["format_version"] = kStateVersion;
  j["models"] = nlohmann::json::array();
  for (size_t k = 0; k < models_.size(); ++k) {
    const ModelInfo& m = models_[k];
    nlohmann::json e = {{"id", m.id}, {"name", m.name}, {"unit", m.unit}, {"symmetric", m.symmetric}, {"source", m.source}, {"file", files_[k]}};
    if (!m.regions.regions.empty()) e["regions"] = nlohmann::json::parse(touch::regions_to_json(m.regions));
    j["models"].push_back(std::move(e));
  }
  if (!viewers_.empty()) {
    j["viewers"] = nlohmann::json::array();
    for (const layout::Viewer& v : viewers_)
      j["viewers"].push_back({{"name", v.name}, {"eye", {v.eye.x(), v.eye.y(), v.eye.z()}}, {"hand", layout::to_string(v.hand)}});
  }
  write_file_atomically(state_file_, j.dump(2) + "\n");
}

std::vector<ModelInfo> ModelRegistry::list() const {
  std::lock_guard lock(mutex_);
  return models_;
}

std::vector<LoadedModel> ModelRegistry::take_startup_models() {
  std::lock_guard lock(mutex_);
  return std::move(startup_);
}

}  // namespace flowput::server
