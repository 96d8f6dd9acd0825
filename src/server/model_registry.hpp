#pragma once
// The models applications registered: checked, turned into perception's ObjectModel, with their
// touch regions (touch/touch_regions.hpp), and kept in a state file so that they survive a
// restart of the server.
//
// State on disk (when a state file is given): STATE (JSON: format_version, models[] with id,
// name, unit, symmetric, source, file, and regions: the touch module's region file format; and
// viewers[] with name, eye [x, y, z] in metres and hand, once an application set them) and
// the mesh files beside it in STATE.models/ (the bytes as registered). Each file is written
// with io/atomic_file.hpp (a temporary file, fsync'd, renamed over the old one), the mesh before
// the JSON that names it: a crash at any moment (SIGKILL, power loss) leaves the old state or the
// new one, never half of one, and every model a call to add() returned for is in it.
//
// Thread safety: every method may be called from any thread (one mutex).
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/mesh.hpp"
#include "layout/sight.hpp"
#include "perception/object_model.hpp"
#include "touch/touch_regions.hpp"

namespace flowput::server {

struct ModelLimits {
  size_t max_mesh_bytes = 64u << 20;     // bytes of a mesh file (data or path)
  size_t max_triangles = 2'000'000;      // triangles of a mesh, after loading
  float min_size = 0.01f;                // metres: smallest bounding-box diagonal (too small to recognise below)
  float max_size = 1.5f;                 // metres: largest bounding-box diagonal (the table is 1.6 m across)
  size_t max_models = 64;
  size_t max_name_length = 64;
  size_t max_regions = 256;              // touch regions of one model
  size_t max_regions_json_bytes = 4u << 20;  // bytes of a request's region file text
};

struct ModelRequest {
  std::string name;
  std::string mesh_data;   // the bytes of a mesh file, or
  std::string mesh_path;   // a file on this machine
  std::string format;      // with mesh_data: "ply", "stl", "obj"
  std::string unit = "m";  // "m", "cm", "mm", "inch"
  bool symmetric = false;
  // Touch regions: the text of a region file (touch_regions.hpp's JSON format), and/or regions
  // given one by one (the gRPC message's); the file's come first. Names unique within the model;
  // triangle and sample indices must exist in the loaded model.
  std::string regions_json;
  std::vector<touch::TouchRegion> regions;
};

struct ModelInfo {
  int id = 0;
  std::string name, unit, source;
  bool symmetric = false;
  Aabb bounds;             // object frame, metres
  size_t triangles = 0, vertices = 0;
  size_t samples = 0;        // points of its 2 mm tracking cloud (what a region's samples index)
  touch::RegionSet regions;  // its touch regions (model = its name)
};

// A model ready for perception: registered, waiting to be handed to the pipeline (which then
// owns the ObjectModel).
struct LoadedModel {
  ModelInfo info;
  std::shared_ptr<perception::ObjectModel> model;
};

class ModelRegistry {
 public:
  // Reads the state file when it exists (InputError naming it when it is broken or a mesh it
  // names does not load: nothing is silently dropped). An empty path keeps nothing on disk.
  explicit ModelRegistry(std::filesystem::path state_file = {}, ModelLimits limits = {});

  // Checks and loads; on success the model is kept (and written to the state file) and returned.
  // Throws RequestError (invalid_argument, already_exists, resource_exhausted, internal when the
  // state cannot be written); a failed request changes nothing.
  LoadedModel add(const ModelRequest& request);

  // Replaces the touch regions of the model named `name` by those of `regions` (its regions_json
  // and regions, checked as add() checks them; none clears them) and writes the state file.
  // Throws RequestError (not_found, invalid_argument, internal when the state cannot be written);
  // a refused request changes nothing: the model keeps the regions it had.
  ModelInfo set_regions(const std::string& name, const ModelRequest& regions);

  std::vector<ModelInfo> list() const;
  // The models read from the state file, once (the caller hands them to perception).
  std::vector<LoadedModel> take_startup_models();
  // The viewers kept in the state file (empty: none kept). Read as numbers and names only; the
  // caller checks them (SceneState::set_viewers).
  std::vector<layout::Viewer> viewers() const;
  // Keeps these viewers (written to the state file at once). Throws RequestError(internal) when
  // the state cannot be written; the viewers kept before stay then.
  void set_viewers(const std::vector<layout::Viewer>& viewers);
  const ModelLimits& limits() const { return limits_; }

 private:
  LoadedModel load(const ModelRequest& r, const std::string& where) const;
  touch::RegionSet regions_of(const ModelRequest& r, size_t triangles, size_t samples, const std::string& where) const;
  void save_locked() const;

  std::filesystem::path state_file_;
  ModelLimits limits_;
  mutable std::mutex mutex_;
  std::vector<ModelInfo> models_;
  std::vector<LoadedModel> startup_;
  std::vector<std::string> files_;  // per model: its mesh file name in STATE.models/
  std::vector<layout::Viewer> viewers_;
  int next_id_ = 1;
};

}  // namespace flowput::server
