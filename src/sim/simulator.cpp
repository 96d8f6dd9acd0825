#include "sim/simulator.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/angles.hpp"
#include "core/error.hpp"
#include "io/image_io.hpp"
#include "io/mesh_io.hpp"
#include "sim/desk_errors.hpp"
#include "sim/path.hpp"
#include "sim/random.hpp"
#include "sim/ray_cast.hpp"
#include "sim/shapes.hpp"
#include "sim/table_rest.hpp"

namespace flowput::sim {

CameraModel kinect_v2_camera() {
  CameraModel c;
  c.width = 512;
  c.height = 424;
  c.fx = 366.94757270064110;
  c.fy = 364.79117165721783;
  c.cx = 242.98551682775121;
  c.cy = 207.69853575457685;
  c.distortion = {9.6558110377123016e-02, -2.8298244017989416e-01, 1.5889951609432634e-04, -5.0751483524871712e-04,
                  1.0523948765859192e-01};
  return c;
}

namespace {

// Touch timing (seconds): the arm reaches in, the finger approaches along its direction, dwells,
// lifts off and the arm leaves.
constexpr float kEnter = 0.5f, kApproach = 0.35f, kLift = 0.3f, kLeave = 0.5f;
constexpr float kApproachDistance = 0.06f;  // metres back along the finger before contact
constexpr float kMinTransfer = 0.25f;       // seconds to move from one touch to the next
// Near-IR reflectance (0..1) of what is not the table (the table's comes from its texture).
constexpr float kIrFloor = 0.35f, kIrOccluder = 0.7f, kIrHand = 0.6f, kIrClutter = 0.3f, kIrObject = 0.85f;

float smoothstep(float a, float b, float t) {
  const float x = std::clamp((t - a) / (b - a), 0.0f, 1.0f);
  return x * x * (3 - 2 * x);
}

CameraModel load_iai_kinect2_calibration(const std::filesystem::path& file) {
  cv::FileStorage fs;
  try {
    fs.open(file.string(), cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw InputError(file.string(), std::string("cannot parse the calibration: ") + e.what());
  }
  if (!fs.isOpened()) throw InputError(file.string(), "cannot open the camera calibration");
  cv::Mat K, D;
  fs["cameraMatrix"] >> K;
  fs["distortionCoefficients"] >> D;
  if (K.rows != 3 || K.cols != 3 || D.total() < 5) throw InputError(file.string(), "expected cameraMatrix (3x3) and distortionCoefficients (5)");
  K.convertTo(K, CV_64F);
  D.convertTo(D, CV_64F);
  CameraModel c = kinect_v2_camera();
  c.fx = K.at<double>(0, 0);
  c.fy = K.at<double>(1, 1);
  c.cx = K.at<double>(0, 2);
  c.cy = K.at<double>(1, 2);
  const double* d = D.ptr<double>();
  c.distortion = {d[0], d[1], d[2], d[3], d[4]};
  c.validate(file.string());
  return c;
}

TriangleMesh load_model(const std::string& model, const std::string& unit, const std::filesystem::path& base, const std::string& where) {
  const auto names = shape_names();
  if (std::find(names.begin(), names.end(), model) != names.end()) return make_shape(model);
  const std::filesystem::path p = std::filesystem::path(model).is_absolute() ? std::filesystem::path(model) : base / model;
  if (!std::filesystem::exists(p)) {
    std::string known;
    for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
    throw InputError(where, "model '" + model + "' is neither a shipped shape (" + known + ") nor a file (" + p.string() + ")");
  }
  MeshLoadOptions opt;
  opt.unit = parse_length_unit(unit);
  return load_mesh(p.string(), opt);
}

ColorImage projector_pattern(const std::string& what, int w, int h, const std::filesystem::path& base) {
  if (what.empty()) return {};
  if (what == "white") return ColorImage(w, h, Rgb8{255, 255, 255});
  if (what == "grid") {
    ColorImage img(w, h, Rgb8{0, 0, 0});
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        if (x % 80 < 3 || y % 80 < 3) img.at(x, y) = {255, 255, 255};
    return img;
  }
  return read_color((base / what).string());
}

// 2^16 standard normal values, the same on every run.
const std::vector<float>& gaussian_table() {
  static const std::vector<float> table = [] {
    std::vector<float> t(1 << 16);
    SplitMix64 r(0x5eed);
    for (auto& v : t) v = r.gaussian();
    return t;
  }();
  return table;
}

ColorImage resized(const ColorImage& img, int w, int h) {
  if (img.width == w && img.height == h) return img;
  cv::Mat src(img.height, img.width, CV_8UC3, const_cast<Rgb8*>(img.data.data()));
  ColorImage out(w, h);
  cv::Mat dst(h, w, CV_8UC3, out.data.data());
  cv::resize(src, dst, dst.size(), 0, 0, cv::INTER_AREA);
  return out;
}

// The parts of the scene that never move: the table, the floor below it and the clutter.
void add_static_scene(const Scenario& sc, const std::vector<TriangleMesh>& clutter_meshes, const std::vector<Pose>& T_table_clutter,
                      RenderScene& out) {
  RenderPlane table;
  table.half_x = sc.table.texture.size_x / 2;
  table.half_y = sc.table.texture.size_y / 2;
  table.instance = kInstanceTable;
  out.planes.push_back(table);
  RenderPlane floor;
  floor.T_world_plane = planar_pose(0, 0, -sc.table.height, 0);
  floor.instance = kInstanceFloor;
  out.planes.push_back(floor);
  for (size_t k = 0; k < clutter_meshes.size(); ++k)
    out.meshes.push_back({&clutter_meshes[k], T_table_clutter[k], static_cast<std::uint16_t>(kInstanceClutter + k), true});
}

}  // namespace

// A touch resolved against its target: the contact point and normal in the target's frame.
struct ResolvedTouch {
  const TouchSpec* spec = nullptr;
  int object = -1;  // -1 = table
  Eigen::Vector3f point, normal;
  int triangle = -1;
};

struct Simulator::Impl {
  std::vector<TriangleMesh> render_models;  // subdivided for the renderer
  std::vector<TriangleMesh> clutter_meshes;
  std::vector<Pose> T_table_clutter;
  std::vector<TriangleMesh> occluder_meshes;
  std::vector<Path> paths;                  // per object; empty path = static
  std::vector<std::vector<Pose>> rest_poses;  // per object, per ObjectSpec::rests entry (tilted, lowest point on z = 0)
  std::vector<std::vector<ResolvedTouch>> touches;  // per hand
  ColorImage projector_image;
  RenderCamera shadow_camera;               // the projector at reduced resolution, for shadows
  std::vector<HandGeometry> hand_geometries;  // per scenario hand
  std::vector<Simulator::RegionNamer> region_namers;  // per object, empty = none
  // The static part (table, floor, clutter) rendered once for the depth camera and the projector,
  // and the table's albedo under each depth pixel: the cameras do not move.
  RenderTarget background, shadow_background;
  std::vector<Rgb8> table_albedo;
  std::vector<float> table_ir;
  // Moving texture items (TableTextureSpec::Item::path), drawn over the table per frame; none:
  // the pre-sampled table albedo above is all (the fast path).
  struct MovingItem {
    size_t index;                           // in the scenario's items
    SurfaceTexture texture;                 // the item alone, its own frame
    Path path;
  };
  std::vector<MovingItem> moving_items;
  std::vector<Eigen::Vector2f> table_xy;    // per depth pixel: where its ray meets z = 0 (only with moving items)
  std::unique_ptr<DeskErrors> desk;         // systematic errors (camera.noise.desk), null when off
  // Per object: its footprint standing upright (table_rest.hpp), for resting it on the warped
  // table top; empty without desk errors (the plane z = 0 is the table).
  std::vector<std::vector<Eigen::Vector3f>> footprints;
  // `T_table_base` (footprint on z = 0) onto the table top, applied to T_table_pose (derived from
  // the base: lifted or tilted above the same spot). T_table_pose itself on an ideal table.
  Pose on_table(const std::vector<Eigen::Vector3f>& footprint_object, const Pose& T_table_base, const Pose& T_table_pose) const {
    if (!desk) return T_table_pose;
    const TableWarp& warp = desk->warp();
    return rest_on_table(footprint_object, T_table_base, [&warp](float x, float y) { return warp.height(x, y); }) * T_table_pose;
  }
  // What each depth pixel shows and its near-IR reflectance, for the desk errors.
  void desk_inputs(const RenderTarget& rt, const SceneState& st, const std::vector<const TableTextureSpec::Item*>& moving_specs,
                   Image<DeskSurface>& surface, Image<float>& ir) const {
    surface.width = ir.width = rt.instance.width;
    surface.height = ir.height = rt.instance.height;
    surface.data.assign(rt.instance.data.size(), DeskSurface::kNone);
    ir.data.assign(rt.instance.data.size(), 0.0f);
    for (size_t i = 0; i < rt.instance.data.size(); ++i) {
      const std::uint16_t id = rt.instance.data[i];
      DeskSurface& s = surface.data[i];
      float& r = ir.data[i];
      if (id == kInstanceTable) {
        s = DeskSurface::kTable;
        Rgb8 albedo;
        if (moving_specs.empty() || !moving_item_at(moving_specs, st.texture_items, table_xy[i], albedo, r)) r = table_ir[i];
      } else if (id == kInstanceFloor) {
        s = DeskSurface::kOther, r = kIrFloor;
      } else if (id >= kInstanceOccluder) {
        s = DeskSurface::kOther, r = kIrOccluder;
      } else if (id >= kInstanceHand) {
        s = DeskSurface::kOther, r = kIrHand;
      } else if (id >= kInstanceClutter) {
        s = DeskSurface::kStanding, r = kIrClutter;
      } else if (id >= kInstanceObject) {
        s = DeskSurface::kStanding, r = kIrObject;
      }
    }
  }
  // The table's albedo and IR reflectance (0..1) at table point p with the moving items at `items`.
  bool moving_item_at(const std::vector<const TableTextureSpec::Item*>& specs, const std::vector<Eigen::Vector3f>& items,
                      const Eigen::Vector2f& p, Rgb8& albedo, float& ir) const {
    for (size_t m = moving_items.size(); m-- > 0;) {  // later ones on top
      const Eigen::Vector3f& q = items[moving_items[m].index];
      const float c = std::cos(q.z()), s = std::sin(q.z());
      const Eigen::Vector2f d = p - q.head<2>();
      const Eigen::Vector2f local(c * d.x() + s * d.y(), -s * d.x() + c * d.y());
      if (!item_covers(*specs[m], local)) continue;
      albedo = moving_items[m].texture.sample(local.x(), local.y());
      ir = moving_items[m].texture.sample_ir(local.x(), local.y()) / 255.0f;
      return true;
    }
    return false;
  }
};

Simulator::Simulator(Scenario s) : scenario_(std::move(s)), impl_(std::make_unique<Impl>()) {
  const std::string& where = scenario_.name;
  // Cameras.
  const CameraSpec& cs = scenario_.camera;
  CameraModel cam = cs.model == "kinect_v2" ? kinect_v2_camera()
                                            : load_iai_kinect2_calibration(scenario_.base_dir / cs.model.substr(6));
  camera_ = RenderCamera(cam, look_at(cs.position, cs.look_at, -Eigen::Vector3f::UnitY()));
  const ProjectorSpec& ps = scenario_.projector;
  CameraModel proj = CameraModel::from_fov(ps.width, ps.height, ps.fov_x_deg * kDeg);
  proj.distortion = {ps.distortion[0], ps.distortion[1], ps.distortion[2], ps.distortion[3], ps.distortion[4]};
  projector_ = RenderCamera(proj, look_at(ps.position, ps.look_at, -Eigen::Vector3f::UnitY()));
  const int sw = std::min(ps.width, 400);
  const int sh = std::max(1, ps.height * sw / ps.width);
  impl_->shadow_camera = RenderCamera(CameraModel::from_fov(sw, sh, ps.fov_x_deg * kDeg), projector_.T_world_camera);
  if (ps.enabled) impl_->projector_image = projector_pattern(ps.image, ps.width, ps.height, scenario_.base_dir);
  // The desk's systematic errors (before the objects: they rest on its warped table top).
  if (scenario_.camera.noise.enabled && scenario_.camera.noise.desk.enabled)  // noise off: ideal depth
    impl_->desk = std::make_unique<DeskErrors>(scenario_.camera.noise.desk, camera_.model, camera_.T_world_camera,
                                               scenario_.table.texture.size_x, scenario_.table.texture.size_y,
                                               mix_seed(scenario_.seed, 3, scenario_.camera.noise.desk.unit));
  // Models.
  for (const auto& o : scenario_.objects) {
    TriangleMesh m = load_model(o.model, o.unit, scenario_.base_dir, where + ": object '" + o.name + "'");
    m.name = o.name;
    impl_->render_models.push_back(subdivide_long_edges(m, 0.01f));
    impl_->footprints.push_back(impl_->desk ? footprint(impl_->render_models.back(), Eigen::Matrix3f::Identity()) : std::vector<Eigen::Vector3f>{});
    models_.push_back(std::move(m));
    if (o.path) {
      std::vector<Eigen::Vector2f> wp = o.path->preset == "paper_215cm" ? paper_test_path() : o.path->waypoints;
      if (o.path->heights.empty()) {
        impl_->paths.emplace_back(wp, o.path->speed, o.path->start);
      } else {
        std::vector<float> tilts;
        for (const float deg : o.path->tilts_deg) tilts.push_back(deg * kDeg);
        impl_->paths.emplace_back(wp, o.path->heights, tilts, o.path->speed, o.path->start);
      }
    } else {
      impl_->paths.emplace_back();
    }
    std::vector<Pose> rests;
    for (const RestSpec& r : o.rests) {
      const Eigen::Matrix3f tilt = (Eigen::AngleAxisf(r.tilt_deg.y() * kDeg, Eigen::Vector3f::UnitY()) *
                                    Eigen::AngleAxisf(r.tilt_deg.x() * kDeg, Eigen::Vector3f::UnitX()))
                                       .toRotationMatrix();
      float lowest = std::numeric_limits<float>::infinity();
      for (const auto& v : models_.back().vertices) lowest = std::min(lowest, (tilt * v).z());
      Pose T_tilt = Pose::Identity();
      T_tilt.linear() = tilt;
      T_tilt.translation().z() = -lowest;
      const Pose T_rest = planar_pose(r.pose.x(), r.pose.y(), 0, r.pose.z() * kDeg) * T_tilt;
      const std::vector<Eigen::Vector3f> feet =
          impl_->desk ? footprint(impl_->render_models.back(), T_rest.linear()) : std::vector<Eigen::Vector3f>{};
      rests.push_back(impl_->on_table(feet, T_rest, T_rest));
    }
    impl_->rest_poses.push_back(std::move(rests));
  }
  for (const auto& c : scenario_.clutter) {
    TriangleMesh m = load_model(c.model, c.unit, scenario_.base_dir, where + ": clutter '" + c.model + "'");
    impl_->clutter_meshes.push_back(subdivide_long_edges(m, 0.01f));
    const Pose T = planar_pose(c.pose.x(), c.pose.y(), 0, c.pose.z() * kDeg);
    const std::vector<Eigen::Vector3f> feet =
        impl_->desk ? footprint(impl_->clutter_meshes.back(), Eigen::Matrix3f::Identity()) : std::vector<Eigen::Vector3f>{};
    impl_->T_table_clutter.push_back(impl_->on_table(feet, T, T));
  }
  for (const auto& occ : scenario_.occluders) {
    size_t k = 0;
    while (scenario_.objects[k].name != occ.object) ++k;
    const Aabb b = models_[k].bounds();
    // Cardboard covering `share` of the object's top-view bounding box, from its rear end, over
    // the whole width; 3 mm thick. Its own frame: centred on the covered part, base at z = 0.
    const float len = std::max(occ.share, 1e-3f) * b.size().x();
    TriangleMesh card = box(len, b.size().y(), 0.003f, 0.02f);
    for (auto& v : card.vertices) v += Eigen::Vector3f(b.min.x() + len / 2, b.center().y(), b.max.z() + occ.height_above);
    impl_->occluder_meshes.push_back(std::move(card));
  }
  // Hands and their touch targets.
  for (size_t hi = 0; hi < scenario_.hands.size(); ++hi) {
    const HandSpec& h = scenario_.hands[hi];
    impl_->hand_geometries.push_back(hand_geometry_for(h.shape, h.finger_width, scenario_.seed, hi));
    std::vector<ResolvedTouch> list;
    for (const auto& t : h.touches) {
      ResolvedTouch r;
      r.spec = &t;
      if (t.target == "table") {
        // The table top (what is on it is not the target): the plane z = 0, or the warped top
        // (a few fixed-point steps along the ray: the warp's slope is at most about 1 %).
        if (t.ray_dir.z() >= 0) throw InputError(where, "a touch on the table needs a downward ray");
        float top = 0;
        for (int it = 0; it < (impl_->desk ? 4 : 1); ++it) {
          r.point = t.ray_from + ((top - t.ray_from.z()) / t.ray_dir.z()) * t.ray_dir;
          top = table_top_height(r.point.x(), r.point.y());
        }
        r.normal = Eigen::Vector3f::UnitZ();
      } else {
        size_t k = 0;
        while (scenario_.objects[k].name != t.target) ++k;
        r.object = static_cast<int>(k);
        const auto hit = ray_cast(models_[k], t.ray_from, t.ray_dir);
        if (!hit)
          throw InputError(where, "hand '" + h.name + "': the touch ray from (" + std::to_string(t.ray_from.x()) + ", " +
                                      std::to_string(t.ray_from.y()) + ", " + std::to_string(t.ray_from.z()) +
                                      ") misses object '" + t.target + "'");
        r.point = hit->point;
        r.normal = hit->normal;
        r.triangle = hit->triangle;
      }
      if (!list.empty()) {
        const TouchSpec& prev = *list.back().spec;
        const float free_s = (t.start - kApproach) - (prev.start + prev.dwell + kLift);
        if (free_s < kMinTransfer - 1e-4f)
          throw InputError(where, "hand '" + h.name + "': the touch at " + std::to_string(t.start) +
                                      " s starts too soon after the one at " + std::to_string(prev.start) +
                                      " s: the finger needs " + std::to_string(kApproach + kLift + kMinTransfer) +
                                      " s between lift-off and the next contact (start >= " +
                                      std::to_string(prev.start + prev.dwell + kLift + kApproach + kMinTransfer) + ")");
      }
      list.push_back(r);
    }
    impl_->touches.push_back(std::move(list));
  }
  // Table.
  texture_ = make_table_texture(scenario_.table.texture);
  for (size_t k = 0; k < scenario_.table.texture.items.size(); ++k) {
    const auto& item = scenario_.table.texture.items[k];
    if (!item.moves()) continue;
    impl_->moving_items.push_back({k, make_item_texture(scenario_.table.texture, k), Path(item.path, item.path_speed, item.path_start)});
  }

  RenderScene statics;
  add_static_scene(scenario_, impl_->clutter_meshes, impl_->T_table_clutter, statics);
  render(camera_, statics, impl_->background);
  make_background(impl_->background);
  render(impl_->shadow_camera, statics, impl_->shadow_background);
  make_background(impl_->shadow_background);
  const size_t n = camera_.rays.size();
  impl_->table_albedo.resize(n);
  impl_->table_ir.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f r = camera_.T_world_camera.linear() * camera_.rays[i];
    const Eigen::Vector3f c = camera_.T_world_camera.translation();
    const Eigen::Vector3f p = c + r * (-c.z() / r.z());  // where the pixel's ray meets z = 0
    impl_->table_albedo[i] = texture_.sample(p.x(), p.y());
    impl_->table_ir[i] = texture_.sample_ir(p.x(), p.y()) / 255.0f;
  }
  if (!impl_->moving_items.empty()) {
    impl_->table_xy.resize(n);
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector3f r = camera_.T_world_camera.linear() * camera_.rays[i];
      const Eigen::Vector3f c = camera_.T_world_camera.translation();
      impl_->table_xy[i] = (c + r * (-c.z() / r.z())).head<2>();
    }
  }
}

Simulator::~Simulator() = default;

float Simulator::table_top_height(float x_m, float y_m) const { return impl_->desk ? impl_->desk->warp().height(x_m, y_m) : 0.0f; }

const std::vector<Pose>& Simulator::T_table_clutter() const { return impl_->T_table_clutter; }

const HandGeometry& Simulator::hand_geometry(size_t hand) const {
  if (hand >= impl_->hand_geometries.size())
    throw std::out_of_range("Simulator::hand_geometry: hand " + std::to_string(hand) + " of " + std::to_string(impl_->hand_geometries.size()));
  return impl_->hand_geometries[hand];
}

Eigen::Vector3f shoulder_position(const Scenario& sc, const HandSpec& h, const Eigen::Vector3f& target) {
  const float half_y = sc.table.texture.size_y / 2, half_x = sc.table.texture.size_x / 2;
  if (h.side == "south") return {target.x() + h.offset, -half_y - 0.35f, 0.30f};
  if (h.side == "north") return {target.x() - h.offset, half_y + 0.35f, 0.30f};
  if (h.side == "east") return {half_x + 0.35f, target.y() + h.offset, 0.30f};
  return {-half_x - 0.35f, target.y() - h.offset, 0.30f};
}

void Simulator::set_region_namer(size_t k, RegionNamer namer) {
  if (k >= scenario_.objects.size())
    throw std::out_of_range("Simulator::set_region_namer: object " + std::to_string(k) + " of " + std::to_string(scenario_.objects.size()));
  impl_->region_namers.resize(scenario_.objects.size());
  impl_->region_namers[k] = std::move(namer);
}

void Simulator::set_projector_image(const ColorImage& image) {
  impl_->projector_image = image.empty() ? image : resized(image, projector_.model.width, projector_.model.height);
}

BopSceneInfo Simulator::scene_info() const {
  BopSceneInfo info;
  info.scenario = scenario_.name;
  info.seed = scenario_.seed;
  info.frame_rate_hz = scenario_.fps;
  info.depth_scale_mm = 1.0;
  info.depth_camera = camera_.model;
  info.T_camera_table = camera_.T_world_camera.inverse();
  if (scenario_.projector.enabled) {
    info.projector = projector_.model;
    info.T_table_projector = projector_.T_world_camera;
  }
  for (size_t k = 0; k < scenario_.objects.size(); ++k) {
    BopObjectModel m;
    m.obj_id = static_cast<int>(k) + 1;
    m.name = scenario_.objects[k].name;
    char buf[64];
    std::snprintf(buf, sizeof buf, "models/obj_%06d.ply", m.obj_id);
    m.model_file = buf;
    m.symmetric = scenario_.objects[k].symmetric;
    info.objects.push_back(m);
  }
  return info;
}

SceneState Simulator::state_at(double time_s, const SceneOverrides& overrides) const {
  for (const auto& [k, T] : overrides.T_table_object)
    if (k >= scenario_.objects.size()) throw std::out_of_range("SceneOverrides: no object " + std::to_string(k));
  for (const auto& [h, p] : overrides.hands)
    if (h >= scenario_.hands.size()) throw std::out_of_range("SceneOverrides: no hand " + std::to_string(h));
  SceneState st;
  st.time_s = time_s;
  const float t = static_cast<float>(time_s);
  for (size_t k = 0; k < scenario_.objects.size(); ++k) {
    const ObjectSpec& o = scenario_.objects[k];
    const Path& path = impl_->paths[k];
    if (!o.rests.empty()) {
      size_t r = 0;
      for (float until = o.rests[0].duration; r + 1 < o.rests.size() && t >= until; until += o.rests[++r].duration) {
      }
      st.T_table_object.push_back(impl_->rest_poses[k][r]);
      st.object_moving.push_back(false);
    } else if (path.waypoints().empty()) {
      const Pose T = planar_pose(o.pose.x(), o.pose.y(), 0, o.pose.z() * kDeg);
      st.T_table_object.push_back(impl_->on_table(impl_->footprints[k], T, T));
      st.object_moving.push_back(false);
    } else {
      // Heights and tilts of the path are above the table top under the object.
      const PathState ps = path.at(t);
      const Pose T_base = planar_pose(ps.position.x(), ps.position.y(), 0, ps.heading + o.path->yaw_offset_deg * kDeg);
      Pose T = T_base;
      T.translation().z() = ps.height;
      if (ps.tilt != 0) T.rotate(Eigen::AngleAxisf(ps.tilt, Eigen::Vector3f::UnitX()));
      st.T_table_object.push_back(impl_->on_table(impl_->footprints[k], T_base, T));
      st.object_moving.push_back(ps.moving);
    }
    if (const auto it = overrides.T_table_object.find(k); it != overrides.T_table_object.end()) {
      st.T_table_object.back() = it->second;
      st.object_moving.back() = false;
    }
  }
  for (const auto& item : scenario_.table.texture.items) st.texture_items.emplace_back(item.centre.x(), item.centre.y(), item.angle);
  for (const auto& m : impl_->moving_items) st.texture_items[m.index].head<2>() = m.path.at(t).position;
  auto shoulder_for = [&](const HandSpec& h, const Eigen::Vector3f& target) { return shoulder_position(scenario_, h, target); };
  for (size_t hi = 0; hi < scenario_.hands.size(); ++hi) {
    const HandSpec& h = scenario_.hands[hi];
    const HandGeometry& geo = impl_->hand_geometries[hi];
    if (const auto it = overrides.hands.find(hi); it != overrides.hands.end()) {
      st.hands.push_back(it->second);
      continue;
    }
    std::optional<HandPose> pose;
    if (!h.carry.empty() && (t < h.carry_start || t >= h.carry_end)) {  // not holding it yet, or no more: out of view
      st.hands.emplace_back();
      continue;
    }
    if (!h.carry.empty()) {
      size_t k = 0;
      while (scenario_.objects[k].name != h.carry) ++k;
      const Pose& T = st.T_table_object[k];
      const Aabb b = models_[k].bounds();
      // The index finger rests on the top near the front, the palm over the object's rear.
      const auto hit = ray_cast(models_[k], Eigen::Vector3f(b.min.x() + 0.7f * b.size().x(), b.center().y(), b.max.z() + 0.1f),
                                -Eigen::Vector3f::UnitZ());
      const Eigen::Vector3f top = hit ? hit->point : Eigen::Vector3f(b.max.x(), 0, b.max.z());
      HandPose p;
      p.finger_dir = (T.linear() * Eigen::Vector3f(1, 0, -0.35f)).normalized();
      p.fingertip = T * top - finger_support(geo, p.finger_dir, T.linear() * Eigen::Vector3f::UnitZ());
      p.shoulder = shoulder_for(h, p.fingertip);
      pose = p;
      TouchContactGt c;
      c.hand = static_cast<int>(hi);
      c.touching = true;
      c.surface = "object";
      c.instance_id = kInstanceObject + static_cast<int>(k);
      c.triangle = hit ? hit->triangle : -1;
      c.point_object = top;
      if (k < impl_->region_namers.size() && impl_->region_namers[k]) c.region = impl_->region_namers[k](top, c.triangle);
      c.point_table = T * top;
      c.normal_table = T.linear() * (hit ? hit->normal : Eigen::Vector3f::UnitZ());
      st.contacts.push_back(c);
    }
    // Where touch j puts the finger at time t: contact point, pre-contact point, direction, and
    // the point out towards the shoulder the arm comes in from.
    struct Geometry {
      Eigen::Vector3f point, normal, contact, pre, away, dir, shoulder;
    };
    const auto& touches = impl_->touches[hi];
    auto geometry = [&](size_t j) {
      const ResolvedTouch& rt = touches[j];
      const TouchSpec& ts = *rt.spec;
      const Pose T = rt.object < 0 ? Pose::Identity() : st.T_table_object[static_cast<size_t>(rt.object)];
      Geometry g;
      g.point = T * rt.point;
      g.normal = (T.linear() * rt.normal).normalized();
      g.shoulder = shoulder_for(h, g.point);
      if (ts.approach) {
        g.dir = *ts.approach;
      } else {
        // From the arm's side, 50° down onto tops, 20° down onto sides, into the surface.
        Eigen::Vector3f horiz(g.point.x() - g.shoulder.x(), g.point.y() - g.shoulder.y(), 0);
        if (g.normal.z() < 0.7f) horiz = Eigen::Vector3f(-g.normal.x(), -g.normal.y(), 0);
        horiz.normalize();
        const float down = (g.normal.z() >= 0.7f ? 50.0f : 20.0f) * kDeg;
        g.dir = (horiz * std::cos(down) - Eigen::Vector3f::UnitZ() * std::sin(down)).normalized();
      }
      // The finger's lowest point along the normal on the contact point (gap: that far off it).
      g.contact = g.point - finger_support(geo, g.dir, g.normal) + g.normal * ts.gap;
      g.pre = g.contact - g.dir * kApproachDistance;
      g.away = g.shoulder + (g.pre - g.shoulder) * 0.35f + Eigen::Vector3f(0, 0, 0.08f);
      return g;
    };
    // A hand's touches follow one another. When the next one starts before this one would have
    // left, the hand moves straight from this one's lift-off to the next one's approach.
    auto lifted = [&](size_t j) { return touches[j].spec->start + touches[j].spec->dwell + kLift; };
    auto enter_begin = [&](size_t j) {
      const float own = touches[j].spec->start - kApproach - kEnter;
      return j > 0 && own < lifted(j - 1) + kLeave ? lifted(j - 1) : own;
    };
    auto leave_end = [&](size_t j) {
      return j + 1 < touches.size() && enter_begin(j + 1) == lifted(j) ? lifted(j) : lifted(j) + kLeave;
    };
    for (size_t j = 0; j < touches.size(); ++j) {
      const TouchSpec& ts = *touches[j].spec;
      if (t < enter_begin(j) || t >= leave_end(j)) continue;
      const Geometry g = geometry(j);
      const bool transfer_in = enter_begin(j) != ts.start - kApproach - kEnter;
      const Eigen::Vector3f from = transfer_in ? geometry(j - 1).pre : g.away;
      Eigen::Vector3f tip, dir = g.dir;
      float gap;
      if (t < ts.start - kApproach) {
        const float a = smoothstep(enter_begin(j), ts.start - kApproach, t);
        tip = from + (g.pre - from) * a;
        if (transfer_in) dir = (geometry(j - 1).dir * (1 - a) + g.dir * a).normalized();
        gap = kApproachDistance + ts.gap;
      } else if (t < ts.start) {
        const float a = smoothstep(ts.start - kApproach, ts.start, t);
        tip = g.pre + (g.contact - g.pre) * a;
        gap = ts.gap + (1 - a) * kApproachDistance;
      } else if (t <= ts.start + ts.dwell) {
        tip = g.contact;
        gap = ts.gap;
      } else if (t < lifted(j)) {
        const float a = smoothstep(ts.start + ts.dwell, lifted(j), t);
        tip = g.contact + (g.pre - g.contact) * a;
        gap = ts.gap + a * kApproachDistance;
      } else {
        tip = g.pre + (g.away - g.pre) * smoothstep(lifted(j), leave_end(j), t);
        gap = kApproachDistance + ts.gap;
      }
      HandPose p;
      p.fingertip = tip;
      p.finger_dir = dir;
      p.shoulder = g.shoulder;
      pose = p;
      if (gap < kApproachDistance + ts.gap) {
        // Ground truth while the finger is near its target: approach, contact, lift-off.
        TouchContactGt c;
        c.hand = static_cast<int>(hi);
        c.distance = std::max(0.0f, gap);
        c.touching = c.distance < 1e-4f;
        c.surface = touches[j].object < 0 ? "table" : "object";
        c.instance_id = touches[j].object < 0 ? 0 : kInstanceObject + touches[j].object;
        c.triangle = touches[j].triangle;
        c.point_object = touches[j].point;
        const int obj = touches[j].object;
        if (obj >= 0 && static_cast<size_t>(obj) < impl_->region_namers.size() && impl_->region_namers[static_cast<size_t>(obj)])
          c.region = impl_->region_namers[static_cast<size_t>(obj)](c.point_object, c.triangle);
        c.point_table = g.point;
        c.normal_table = g.normal;
        st.contacts.push_back(c);
      }
      break;
    }
    st.hands.push_back(pose);
  }
  for (size_t k = 0; k < scenario_.occluders.size(); ++k) {
    size_t o = 0;
    while (scenario_.objects[o].name != scenario_.occluders[k].object) ++o;
    st.T_table_occluder.push_back(st.T_table_object[o]);
  }
  return st;
}

BopFrame Simulator::frame(int index) const {
  BopFrame f;
  frame(index, f);
  return f;
}

namespace {
template <typename T>
void fit(Image<T>& img, int w, int h) {
  if (img.width != w || img.height != h) img = Image<T>(w, h);
}
// Projector light arriving at table point p with normal n: a gain per channel (0 where the
// projector does not reach p or its own view hits something nearer first: a shadow).
// frame() and view() light the scene with it.
Eigen::Vector3f projector_light(const RenderCamera& projector, const Pose& T_projector_world, const RenderCamera& shadow_camera,
                                const DepthImage& shadow_depth, const ColorImage& image, float brightness,
                                const Eigen::Vector3f& p, const Eigen::Vector3f& n) {
  const Eigen::Vector3f q = T_projector_world * p;
  const auto uv = projector.model.project(q.cast<double>());
  if (!uv || uv->x() < -0.5 || uv->y() < -0.5 || uv->x() >= projector.model.width - 0.5 || uv->y() >= projector.model.height - 0.5)
    return Eigen::Vector3f::Zero();
  if (const auto suv = shadow_camera.model.project(q.cast<double>())) {
    const int sx = std::clamp(static_cast<int>(std::lround(suv->x())), 0, shadow_depth.width - 1);
    const int sy = std::clamp(static_cast<int>(std::lround(suv->y())), 0, shadow_depth.height - 1);
    const float sz = shadow_depth.at(sx, sy);
    if (sz > 0 && q.z() > sz + 0.01f) return Eigen::Vector3f::Zero();
  }
  const Rgb8 px = image.at(static_cast<int>(std::lround(uv->x())), static_cast<int>(std::lround(uv->y())));
  const Eigen::Vector3f centre = projector.T_world_camera.translation();
  const float gain = brightness * std::max(0.0f, n.dot((centre - p).normalized())) * 0.9f / 255.0f;
  return gain * Eigen::Vector3f(px.r, px.g, px.b);
}

}  // namespace

void Simulator::frame(int index, const SceneOverrides& overrides, BopFrame& f) const {
  const double t = index / static_cast<double>(scenario_.fps);
  const SceneState st = state_at(t, overrides);
  const Scenario& sc = scenario_;
  std::vector<const TableTextureSpec::Item*> moving_specs;
  for (const auto& m : impl_->moving_items) moving_specs.push_back(&sc.table.texture.items[m.index]);

  // What moves, rendered over the static background: objects first (their index is their
  // number), then hands and occluders.
  RenderScene scene;
  for (size_t k = 0; k < impl_->render_models.size(); ++k)
    scene.meshes.push_back({&impl_->render_models[k], st.T_table_object[k], static_cast<std::uint16_t>(kInstanceObject + k), true});
  std::vector<TriangleMesh> hand_meshes;
  hand_meshes.reserve(st.hands.size());
  std::vector<int> hand_index;
  for (size_t h = 0; h < st.hands.size(); ++h)
    if (st.hands[h]) {
      hand_meshes.push_back(hand_mesh(*st.hands[h], impl_->hand_geometries[h]));
      hand_index.push_back(static_cast<int>(h));
    }
  for (size_t k = 0; k < hand_meshes.size(); ++k)
    // The hand is a union of overlapping closed parts: back faces of one may be the visible
    // boundary nowhere, so culling stays correct.
    scene.meshes.push_back({&hand_meshes[k], Pose::Identity(), static_cast<std::uint16_t>(kInstanceHand + hand_index[k]), true});
  for (size_t k = 0; k < impl_->occluder_meshes.size(); ++k)
    if (t >= sc.occluders[k].start)  // out of view until it arrives
      scene.meshes.push_back({&impl_->occluder_meshes[k], st.T_table_occluder[k], static_cast<std::uint16_t>(kInstanceOccluder + k), true});

  // Buffers are reused between frames of the same thread (frame() stays const and thread-safe).
  thread_local RenderTarget rt, shadow;
  render_over(camera_, impl_->background, scene, rt);

  f.image_id = index;
  f.timestamp_s = t;
  f.camera = camera_.model;
  f.T_camera_world = camera_.T_world_camera.inverse();
  // Systematic errors of a real desk (when on), then the random noise.
  const DepthImage* clean = &rt.depth;
  if (impl_->desk) {
    thread_local Image<DeskSurface> desk_surface;
    thread_local Image<float> desk_ir;
    thread_local DepthImage desk_depth;
    impl_->desk_inputs(rt, st, moving_specs, desk_surface, desk_ir);
    impl_->desk->apply(rt.depth, desk_surface, desk_ir, t, desk_depth);
    clean = &desk_depth;
  }
  apply_depth_noise(*clean, rt.cos_incidence, camera_.model, sc.camera.noise, mix_seed(sc.seed, 1, static_cast<std::uint64_t>(index)), f.depth);
  f.instances.width = rt.instance.width;
  f.instances.height = rt.instance.height;
  f.instances.data.assign(rt.instance.data.begin(), rt.instance.data.end());

  // Surface appearance per pixel: albedo in visible light and in near IR.
  const int W = camera_.model.width, H = camera_.model.height;
  const Eigen::Matrix3f R = camera_.T_world_camera.linear();
  const Eigen::Vector3f c = camera_.T_world_camera.translation();
  const bool projecting = !impl_->projector_image.empty();
  if (projecting) render_over(impl_->shadow_camera, impl_->shadow_background, scene, shadow);
  const Pose T_projector_world = projector_.T_world_camera.inverse();
  fit(f.rgb, W, H);
  fit(f.ir, W, H);
  fit(f.hand_mask, W, H);
  f.gt.clear();
  f.gt_info.clear();
  // Sensor noise of the colour and IR images: Gaussian draws from a fixed table, entered at a
  // per-frame random offset (a full Box–Muller per pixel and channel costs more than the rest
  // of the shading).
  const std::vector<float>& gauss = gaussian_table();
  SplitMix64 rng(mix_seed(sc.seed, 2, static_cast<std::uint64_t>(index)));
  size_t gi = rng.next() & (gauss.size() - 1);
  const size_t g_step = (rng.next() & 0xffff) * 2 + 1;  // odd: walks the whole table
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      const size_t i = static_cast<size_t>(y) * W + x;
      const std::uint16_t id = rt.instance.data[i];
      Rgb8 albedo{0, 0, 0};
      float ir_albedo = 0;
      const float z = rt.depth.data[i];
      if (id == kInstanceTable) {
        if (moving_specs.empty() || !impl_->moving_item_at(moving_specs, st.texture_items, impl_->table_xy[i], albedo, ir_albedo)) {
          albedo = impl_->table_albedo[i];
          ir_albedo = impl_->table_ir[i];
        }
      } else if (id == kInstanceFloor) {
        albedo = {95, 85, 75};
        ir_albedo = kIrFloor;
      } else if (id >= kInstanceOccluder) {
        albedo = {185, 150, 110};  // brown cardboard
        ir_albedo = kIrOccluder;
      } else if (id >= kInstanceHand) {
        albedo = {222, 170, 140};  // skin reflects near IR well
        ir_albedo = kIrHand;
      } else if (id >= kInstanceClutter) {
        albedo = sc.clutter[id - kInstanceClutter].color;
        ir_albedo = kIrClutter;
      } else if (id >= kInstanceObject) {
        albedo = sc.objects[id - kInstanceObject].color;
        ir_albedo = kIrObject;  // white PLA
      }
      f.hand_mask.data[i] = id >= kInstanceHand && id < kInstanceOccluder ? 255 : 0;
      if (id == 0 || z <= 0) {
        f.rgb.data[i] = {0, 0, 0};
        f.ir.data[i] = 0;
        continue;
      }
      const Eigen::Vector3f& n = rt.normal_world.data[i];
      // Room light from above: ambient plus a diffuse term on upward faces.
      float light = 0.55f + 0.3f * std::max(0.0f, n.z());
      float pr = 0, pg = 0, pb = 0;
      if (projecting) {
        const Eigen::Vector3f l = projector_light(projector_, T_projector_world, impl_->shadow_camera, shadow.depth, impl_->projector_image,
                                                  sc.projector.brightness, c + R * (camera_.rays[i] * z), n);
        pr = l.x(), pg = l.y(), pb = l.z();
      }
      auto channel = [&](std::uint8_t a, float extra) {
        gi = (gi + g_step) & (gauss.size() - 1);
        const float v = a * (light + extra) + 1.5f * gauss[gi];
        return static_cast<std::uint8_t>(std::clamp(v, 0.0f, 255.0f));
      };
      f.rgb.data[i] = {channel(albedo.r, pr), channel(albedo.g, pg), channel(albedo.b, pb)};
      // Active IR: the sensor's own illumination falls off with distance squared and with
      // incidence; ambient and projector light are filtered out (§5.1.5).
      gi = (gi + g_step) & (gauss.size() - 1);
      const float ir = ir_albedo * rt.cos_incidence.data[i] * 3000.0f / (z * z) * (1.0f + 0.01f * gauss[gi]);
      f.ir.data[i] = static_cast<std::uint16_t>(std::clamp(ir, 0.0f, 65535.0f));
    }
  }

  // Ground truth: poses and visibility of the tangibles (one pass over the instance image).
  const size_t n_obj = sc.objects.size();
  std::vector<int> visib(n_obj, 0), valid(n_obj, 0);
  std::vector<std::array<int, 4>> box(n_obj, {W, H, -1, -1});  // x0, y0, x1, y1
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const size_t i = static_cast<size_t>(y) * W + x;
      const int k = static_cast<int>(rt.instance.data[i]) - kInstanceObject;
      if (k < 0 || k >= static_cast<int>(n_obj)) continue;
      ++visib[k];
      valid[k] += f.depth.data[i] > 0;
      auto& b = box[k];
      b[0] = std::min(b[0], x), b[1] = std::min(b[1], y), b[2] = std::max(b[2], x), b[3] = std::max(b[3], y);
    }
  for (size_t k = 0; k < n_obj; ++k) {
    BopObjectGt g;
    g.obj_id = static_cast<int>(k) + 1;
    g.instance_id = kInstanceObject + static_cast<int>(k);
    g.T_camera_object = f.T_camera_world * st.T_table_object[k];
    f.gt.push_back(g);
    BopObjectInfo info;
    info.px_count_all = rt.px_count_all[k];
    info.bbox_obj = rt.bbox_all[k];
    info.px_count_visib = visib[k];
    info.px_count_valid = valid[k];
    if (box[k][2] >= 0) info.bbox_visib = {box[k][0], box[k][1], box[k][2] - box[k][0] + 1, box[k][3] - box[k][1] + 1};
    info.visib_fract = info.px_count_all > 0 ? static_cast<float>(info.px_count_visib) / info.px_count_all : 0.0f;
    f.gt_info.push_back(info);
  }
  f.contacts = st.contacts;
}

ColorImage Simulator::view(const CameraModel& model, const Pose& T_table_camera, double time_s, const SceneOverrides& overrides) const {
  const SceneState st = state_at(time_s, overrides);
  const Scenario& sc = scenario_;
  std::vector<const TableTextureSpec::Item*> moving_specs;
  for (const auto& m : impl_->moving_items) moving_specs.push_back(&sc.table.texture.items[m.index]);
  // Everything, static or not: no background was rendered for this camera.
  RenderScene moving, all;
  for (size_t k = 0; k < impl_->render_models.size(); ++k)
    moving.meshes.push_back({&impl_->render_models[k], st.T_table_object[k], static_cast<std::uint16_t>(kInstanceObject + k), true});
  std::vector<TriangleMesh> hand_meshes;
  hand_meshes.reserve(st.hands.size());
  for (size_t h = 0; h < st.hands.size(); ++h)
    if (st.hands[h]) {
      hand_meshes.push_back(hand_mesh(*st.hands[h], impl_->hand_geometries[h]));
      moving.meshes.push_back({&hand_meshes.back(), Pose::Identity(), static_cast<std::uint16_t>(kInstanceHand + h), true});
    }
  for (size_t k = 0; k < impl_->occluder_meshes.size(); ++k)
    if (time_s >= sc.occluders[k].start)  // out of view until it arrives
      moving.meshes.push_back({&impl_->occluder_meshes[k], st.T_table_occluder[k], static_cast<std::uint16_t>(kInstanceOccluder + k), true});
  add_static_scene(sc, impl_->clutter_meshes, impl_->T_table_clutter, all);
  all.meshes.insert(all.meshes.end(), moving.meshes.begin(), moving.meshes.end());
  const RenderCamera cam(model, T_table_camera);
  RenderTarget rt, shadow;
  render(cam, all, rt);
  const bool projecting = !impl_->projector_image.empty();
  if (projecting) render_over(impl_->shadow_camera, impl_->shadow_background, moving, shadow);
  const Pose T_projector_world = projector_.T_world_camera.inverse();
  const Eigen::Vector3f c = T_table_camera.translation();
  const Eigen::Matrix3f R = T_table_camera.linear();
  ColorImage out(model.width, model.height);
  for (size_t i = 0; i < out.data.size(); ++i) {
    const std::uint16_t id = rt.instance.data[i];
    const float z = rt.depth.data[i];
    if (id == 0 || z <= 0) continue;
    const Eigen::Vector3f p = c + R * (cam.rays[i] * z);
    // The same albedos and lights as frame() (there: per depth pixel, precomputed for the table).
    Rgb8 albedo{0, 0, 0};
    float item_ir = 0;
    if (id == kInstanceTable) {
      if (moving_specs.empty() || !impl_->moving_item_at(moving_specs, st.texture_items, p.head<2>(), albedo, item_ir))
        albedo = texture_.sample(p.x(), p.y());
    }
    else if (id == kInstanceFloor) albedo = {95, 85, 75};
    else if (id >= kInstanceOccluder) albedo = {185, 150, 110};
    else if (id >= kInstanceHand) albedo = {222, 170, 140};
    else if (id >= kInstanceClutter) albedo = sc.clutter[id - kInstanceClutter].color;
    else if (id >= kInstanceObject) albedo = sc.objects[id - kInstanceObject].color;
    const Eigen::Vector3f& n = rt.normal_world.data[i];
    const float light = 0.55f + 0.3f * std::max(0.0f, n.z());
    float pr = 0, pg = 0, pb = 0;
    if (projecting) {
      const Eigen::Vector3f l = projector_light(projector_, T_projector_world, impl_->shadow_camera, shadow.depth, impl_->projector_image,
                                                sc.projector.brightness, p, n);
      pr = l.x(), pg = l.y(), pb = l.z();
    }
    auto channel = [&](std::uint8_t a, float extra) { return static_cast<std::uint8_t>(std::clamp(a * (light + extra), 0.0f, 255.0f)); };
    out.data[i] = {channel(albedo.r, pr), channel(albedo.g, pg), channel(albedo.b, pb)};
  }
  return out;
}

}  // namespace flowput::sim
