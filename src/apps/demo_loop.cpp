#include "apps/demo_loop.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <limits>
#include <cmath>
#include <future>

#include "apps/content.hpp"
#include "core/angles.hpp"
#include "core/error.hpp"
#include "layout/picture.hpp"
#include "render/uv.hpp"
#include "touch/touch_contacts.hpp"
#include "touch/touch_tracker.hpp"

namespace flowput::apps {

namespace {



// The object's top-view bounding box in the table frame, grown by `grow` metres.
std::vector<Eigen::Vector2f> footprint(const TriangleMesh& m, const Pose& T, float grow) {
  const Aabb b = m.bounds();
  std::vector<Eigen::Vector2f> poly;
  for (const auto& c : {Eigen::Vector2f(b.min.x() - grow, b.min.y() - grow), Eigen::Vector2f(b.max.x() + grow, b.min.y() - grow),
                        Eigen::Vector2f(b.max.x() + grow, b.max.y() + grow), Eigen::Vector2f(b.min.x() - grow, b.max.y() + grow)})
    poly.push_back((T * Eigen::Vector3f(c.x(), c.y(), 0)).head<2>());
  return poly;
}

std::vector<cv::Point> to_cells(const surface::TableGrid& g, const std::vector<Eigen::Vector2f>& poly) {
  std::vector<cv::Point> pts;
  for (const auto& p : poly) {
    const Eigen::Vector2f c = g.to_cell(p);
    pts.emplace_back(static_cast<int>(std::lround(c.x())), static_cast<int>(std::lround(c.y())));
  }
  return pts;
}

}  // namespace

std::string renderer_unavailable() {
  const CameraModel cam = CameraModel::from_fov(64, 48, 0.8);
  const auto created = render::Renderer::create(cam, look_at({0, 0, 1}, {0, 0, 0}, {0, 1, 0}));
  return created ? std::string() : created.error;
}

DemoLoop::DemoLoop(const sim::Scenario& scenario, App& app, DemoConfig cfg)
    : sim_(scenario), app_(app), cfg_(std::move(cfg)), cache_(cfg_.cache), layout_(cfg_.layout) {
  const sim::Scenario& sc = sim_.scenario();
  if (!sc.projector.enabled) throw InputError(sc.name, "the scenario's projector is disabled (projector: {enabled: false})");
  const auto& meshes = sim_.object_models();
  for (size_t k = 0; k < meshes.size(); ++k) {
    meshes_[sc.objects[k].model] = &meshes[k];
    if (db_.find(sc.objects[k].model) < 0) db_.add(perception::ObjectModel(sc.objects[k].model, meshes[k]));
  }
  perception_ = std::make_unique<perception::Perception>(db_, sim_.depth_camera(), sim_.T_table_camera());
  tracker_ = std::make_unique<touch::TouchTracker>();
  auto created = render::Renderer::create(sim_.projector_camera(), sim_.T_table_projector(), cfg_.renderer);
  if (!created) throw InputError("render", created.error);
  renderer_ = std::move(created.renderer);

  const float hx = sc.table.texture.size_x / 2, hy = sc.table.texture.size_y / 2;
  grid_ = surface::TableGrid::covering(-hx, -hy, hx, hy, cfg_.cell);
  mapper_ = std::make_unique<surface::TableMapper>(grid_, sim_.depth_camera(), sim_.T_table_camera());
  const CameraModel& pc = sim_.projector_camera();
  coverage_ = surface::projector_footprint(grid_, pc, sim_.T_table_projector(), ColorImage(pc.width, pc.height, Rgb8{255, 255, 255}));
  // Keep a margin from the projector's border: content there is cut off by calibration error.
  cv::erode(coverage_, coverage_, cv::Mat(), {-1, -1}, 3);
  projector_image_ = ColorImage(pc.width, pc.height);

  eye_ = CameraModel::from_fov(std::max(1, cfg_.view_width), std::max(1, cfg_.view_height), cfg_.view_fov_deg * kDeg);
  T_table_eye_ = look_at({cfg_.view_target.x(), -hy - 0.45f, 0.45f}, cfg_.view_target, -Eigen::Vector3f::UnitZ());

  // The viewers: the config's, or one per side touching hands come from.
  viewers_ = cfg_.viewers;
  if (viewers_.empty()) {
    std::vector<std::string> sides;
    for (const auto& h : sc.hands) {
      const bool touches = !h.touches.empty() || std::any_of(cfg_.element_touches.begin(), cfg_.element_touches.end(),
                                                             [&](const ElementTouch& et) { return et.hand == h.name; });
      if (touches && std::find(sides.begin(), sides.end(), h.side) == sides.end()) sides.push_back(h.side);
    }
    std::stable_partition(sides.begin(), sides.end(), [](const std::string& side) { return side == "south"; });
    if (sides.empty()) sides.push_back("south");
    layout::SightConfig seats = cfg_.sight;
    seats.seat_distance = 0.45f;
    seats.seat_height = 0.45f;
    for (const std::string& side : sides) viewers_.push_back(layout::seat(grid_, side, seats));
  }
  for (const layout::Viewer& v : viewers_) layout::check_viewer(grid_, v, cfg_.sight);
  sight_.assign(viewers_.size(), layout::HiddenMask(cfg_.sight));
  projector_sight_ = layout::HiddenMask(cfg_.sight);

  for (size_t h = 0; h < sc.hands.size(); ++h) hand_index_[sc.hands[h].name] = h;
  carry_windows_.assign(sc.hands.size(), {-1e9, 1e9});
  for (size_t h = 0; h < sc.hands.size(); ++h) {
    if (sc.hands[h].carry.empty() || !cfg_.carry_only_while_moving) continue;
    for (const auto& o : sc.objects)
      if (o.name == sc.hands[h].carry && o.path && o.path->waypoints.size() >= 2) {
        float length = 0;
        for (size_t w = 1; w < o.path->waypoints.size(); ++w) length += (o.path->waypoints[w] - o.path->waypoints[w - 1]).norm();
        carry_windows_[h] = {o.path->start - cfg_.carry_margin_s, o.path->start + length / o.path->speed + cfg_.carry_margin_s};
      }
  }
  for (const auto& et : cfg_.element_touches) {
    const auto it = hand_index_.find(et.hand);
    if (it == hand_index_.end()) throw InputError(sc.name, "scripted touch on '" + et.element + "': no hand named '" + et.hand + "'");
  }
}

DemoLoop::~DemoLoop() = default;

int DemoLoop::num_frames() const { return cfg_.frames > 0 ? cfg_.frames : sim_.num_frames(); }

sim::SceneOverrides DemoLoop::overrides(double t) const {
  sim::SceneOverrides o;
  const sim::Scenario& sc = sim_.scenario();
  for (size_t h = 0; h < carry_windows_.size(); ++h)
    if (t < carry_windows_[h].first || t > carry_windows_[h].second) o.hands[h] = std::nullopt;
  // Scripted touches on elements: the arm reaches in over 0.5 s to 6 cm before the contact, the
  // finger comes down the last 6 cm in 0.35 s, stays, and lifts in 0.3 s (like the simulator's own).
  const float r = 0.008f;  // the simulated fingertip's radius (sim::HandGeometry)
  for (const auto& et : cfg_.element_touches) {
    const size_t h = hand_index_.at(et.hand);
    const double t0 = et.time_s - 0.85, t1 = et.time_s - 0.35, t2 = et.time_s, t3 = et.time_s + et.dwell_s, t4 = t3 + 0.3;
    if (t < t0 || t > t4) {
      if (!o.hands.count(h)) o.hands[h] = std::nullopt;
      continue;
    }
    const auto el = std::find_if(shown_.begin(), shown_.end(), [&](const ShownElement& s) { return s.id == et.element; });
    if (el == shown_.end()) {
      o.hands[h] = std::nullopt;
      continue;
    }
    const float c = std::cos(el->angle), s = std::sin(el->angle);
    const Eigen::Vector2f d((et.local.x() - 0.5f) * el->size.x(), (0.5f - et.local.y()) * el->size.y());
    const Eigen::Vector2f p2 = el->centre + Eigen::Vector2f(c * d.x() - s * d.y(), s * d.x() + c * d.y());
    const std::string& side = sc.hands[h].side;
    const float hx = sc.table.texture.size_x / 2, hy = sc.table.texture.size_y / 2, off = sc.hands[h].offset;
    Eigen::Vector3f shoulder = side == "north" ? Eigen::Vector3f(p2.x() - off, hy + 0.35f, 0.30f)
                               : side == "east" ? Eigen::Vector3f(hx + 0.35f, p2.y() + off, 0.30f)
                               : side == "west" ? Eigen::Vector3f(-hx - 0.35f, p2.y() - off, 0.30f)
                                                : Eigen::Vector3f(p2.x() + off, -hy - 0.35f, 0.30f);
    Eigen::Vector3f horiz(p2.x() - shoulder.x(), p2.y() - shoulder.y(), 0);
    horiz.normalize();
    const Eigen::Vector3f dir = (horiz * std::cos(50 * kDeg) - Eigen::Vector3f::UnitZ() * std::sin(50 * kDeg)).normalized();
    const Eigen::Vector3f contact(p2.x(), p2.y(), r);
    const Eigen::Vector3f pre = contact - dir * 0.06f;
    const Eigen::Vector3f away = shoulder + (pre - shoulder) * 0.35f + Eigen::Vector3f(0, 0, 0.08f);
    auto mix = [](const Eigen::Vector3f& a, const Eigen::Vector3f& b, double u) {
      const float w = static_cast<float>(std::clamp(u, 0.0, 1.0));
      const float e = w * w * (3 - 2 * w);
      return Eigen::Vector3f(a + (b - a) * e);
    };
    sim::HandPose pose;
    pose.finger_dir = dir;
    pose.shoulder = shoulder;
    if (t < t1) pose.fingertip = mix(away, pre, (t - t0) / (t1 - t0));
    else if (t < t2) pose.fingertip = mix(pre, contact, (t - t1) / (t2 - t1));
    else if (t < t3) pose.fingertip = contact;
    else pose.fingertip = mix(contact, pre, (t - t3) / (t4 - t3));
    o.hands[h] = pose;
  }
  return o;
}

void DemoLoop::log(double t, const std::string& kind, const std::string& detail) {
  DemoEvent e{frame_.index, t, kind, detail};
  frame_.events.push_back(e);
  events_.push_back(e);
}

const DemoFrame& DemoLoop::step() {
  if (done()) throw InputError("DemoLoop::step", "the demo has run all its " + std::to_string(num_frames()) + " frames");
  const sim::Scenario& sc = sim_.scenario();
  const int i = next_++;
  const double t = i / static_cast<double>(sc.fps), dt = 1.0 / sc.fps;
  DemoFrame& f = frame_;
  f.index = i;
  f.time_s = t;
  f.events.clear();
  f.grid = grid_;

  // 1. The simulated sensors, lit by the last projector frame.
  const sim::SceneOverrides ov = overrides(t);
  sim_.frame(i, ov, f.sensor);
  f.truth = sim_.state_at(t, ov);

  // 2. Perception and 3. touch.
  f.perception = perception_->process(f.sensor.depth, t);
  const touch::ContactCamera cam = touch::ContactCamera::from(sim_.depth_camera(), sim_.T_table_camera());
  const touch::ContactResult contacts = touch::find_contacts(f.perception.bodies, f.perception.objects, db_, cam);
  f.touches = tracker_->update(contacts.contacts, f.perception.bodies, t);
  AppFrame af;
  af.time_s = t;
  af.shown = shown_;
  for (const auto& o : f.perception.objects) {
    if (o.status == perception::TrackStatus::recognised) log(t, "recognised", o.model_name + " (track " + std::to_string(o.id) + ")");
    if (o.status == perception::TrackStatus::lost) {
      log(t, "lost", o.model_name + " (track " + std::to_string(o.id) + ")");
      continue;
    }
    // Moves, debounced: 3 frames moving start one, 10 still frames end it.
    int& mv = moving_frames_[o.id];
    int& st = still_frames_[o.id];
    mv = o.moving ? mv + 1 : 0;
    st = o.moving ? 0 : st + 1;
    if (!moving_[o.id] && mv >= 3) {
      moving_[o.id] = true;
      log(t, "move started", o.model_name);
    } else if (moving_[o.id] && st >= 10) {
      moving_[o.id] = false;
      const Eigen::Vector3f p = o.T_table_object.translation();
      char buf[96];
      std::snprintf(buf, sizeof buf, "%s at (%.3f, %.3f) m", o.model_name.c_str(), p.x(), p.y());
      log(t, "move ended", buf);
    }
    af.objects.push_back({o.id, o.model_name, o.T_table_object, o.moving || moving_[o.id]});
  }
  for (touch::TouchEvent& e : f.touches) {
    const touch::TouchContact& c = e.contact;
    AppTouch at;
    at.touch_id = e.touch_id;
    at.phase = e.phase;
    at.on_object = c.surface == touch::SurfaceKind::object;
    at.object_id = c.object_id;
    at.position_table = e.position_table;
    at.position_object = e.position_object;
    if (at.on_object) {
      const auto it = cfg_.regions.find(c.model_name);
      if (it != cfg_.regions.end()) e.region = it->second.region_at(c.point_object, c.sample, c.triangle);
    }
    at.region = e.region;
    af.touches.push_back(at);
    if (e.phase != touch::TouchPhase::up && !at.on_object)
      for (const ShownElement& s : shown_)
        if (s.local(e.position_table.head<2>()).x() >= 0) touched_at_[s.id] = t;
    if (e.phase == touch::TouchPhase::down) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "%s%s%s at (%.3f, %.3f, %.3f) m", at.on_object ? c.model_name.c_str() : "table",
                    e.region.empty() ? "" : " region ", e.region.c_str(), e.position_table.x(), e.position_table.y(), e.position_table.z());
      log(t, "touch", buf);
    }
  }

  // 4. The app: scripted actions due now, then this frame.
  for (const auto& a : cfg_.actions)
    if (a.time_s > t - dt && a.time_s <= t && !app_.act(a.action, t)) log(t, "action ignored", a.action);
  f.app = app_.update(af);
  for (const auto& e : f.app.events) log(t, e.kind, e.detail);

  // 5. Surface: the table map, its projectability through the cache (the camera sees our own
  // light: cells lit by the last frame keep their clean colour), unusable outside the projector.
  mapper_->build(f.sensor.depth, f.sensor.rgb, f.sensor.ir, table_);
  f.projected = surface::projector_footprint(grid_, sim_.projector_camera(), sim_.T_table_projector(), projector_image_, 8, table_.height);
  surface::ProjectabilityMap pm = cache_.update(table_, f.projected);
  pm.P = pm.P.clone();
  pm.P.setTo(255, coverage_ == 0);
  // Hands and arms: the table under them and behind them from the camera keeps its former P (an
  // arm reaching for an element must not turn the table under it bad and chase the element off).
  std::vector<Eigen::Vector3f> body_points;
  for (const auto& b : f.perception.bodies) body_points.insert(body_points.end(), b.points_table.begin(), b.points_table.end());
  cv::Mat1b body = surface::body_cells(grid_, body_points, sim_.T_table_camera().translation(), cfg_.body_margin);
  if (body.empty()) body = cv::Mat1b(grid_.rows, grid_.cols, std::uint8_t{0});
  f.P = body_P_.apply(pm.P, body);

  // Obstacles: raised cells but the bodies' (a hand on an element must not push it away), then
  // every tracked object's footprint (a hand touching an object merges with it).
  cv::Mat1b raised(grid_.rows, grid_.cols, std::uint8_t{0});
  for (int r = 0; r < grid_.rows; ++r)
    for (int c = 0; c < grid_.cols; ++c)
      if (std::isfinite(table_.height(r, c)) && table_.height(r, c) > cfg_.obstacle_height) raised(r, c) = 255;
  raised.setTo(0, body);
  for (const auto& o : af.objects) {
    const auto m = meshes_.find(o.model);
    if (m == meshes_.end()) continue;
    const auto cells = to_cells(grid_, footprint(*m->second, o.T_table_object, 0.005f));
    cv::fillConvexPoly(raised, cells, cv::Scalar(255));
  }
  const int grow = cfg_.obstacle_grow + static_cast<int>(std::ceil(cfg_.element_gap / grid_.cell));
  if (grow > 0) cv::dilate(raised, raised, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * grow + 1, 2 * grow + 1}));
  // Lines of sight over the objects (hands and arms are transient and cast none): the projector's
  // shadow is an obstacle and unusable, each viewer's hidden table is their elements' c_vis.
  // Over the heights held against the depth noise, as the server's: a noise spike of a few
  // millimetres casts no shadow, and a still scene redraws (almost) no column.
  cv::Mat1f measured = table_.height.clone();
  measured.setTo(0.0f, body);
  if (height_sigma_.empty())
    height_sigma_ = layout::range_sigma(grid_, sim_.T_table_camera().translation(), [](float z) { return touch::DepthSigmaTable{}(z); });
  const cv::Mat1f& heights = held_heights_.update(measured, height_sigma_);
  f.unlit = projector_sight_.update(grid_, heights, sim_.T_table_projector().translation()).clone();
  raised.setTo(255, f.unlit);
  f.P = f.P.clone();
  f.P.setTo(255, f.unlit);
  f.hidden.clear();
  for (size_t v = 0; v < viewers_.size(); ++v) f.hidden.push_back(sight_[v].update(grid_, heights, viewers_[v].eye).clone());
  f.obstacles = raised;

  // 6. Layout of the app's elements, anchored on their objects as tracked now.
  auto object = [&](int id) -> const AppObject* {
    for (const auto& o : af.objects)
      if (o.id == id) return &o;
    return nullptr;
  };
  f.elements.clear();
  std::vector<Eigen::Vector3f> anchors3;
  std::vector<const AppElement*> sources;
  for (const auto& e : f.app.elements) {
    const AppObject* o = e.object_id ? object(e.object_id) : nullptr;
    if (e.object_id && !o) continue;  // its object is not tracked now
    const Eigen::Vector3f a = o ? Eigen::Vector3f(o->T_table_object * e.anchor) : e.anchor;
    layout::Element le;
    le.id = e.id;
    le.width = e.size.x();
    le.height = e.size.y();
    le.anchor = a.head<2>();
    le.s_min = std::min(e.s_min, 1.0f);
    // For the viewer nearest its anchor: facing them, ±25° about that.
    float nearest = std::numeric_limits<float>::infinity();
    for (size_t v = 0; v < viewers_.size(); ++v)
      if (const float d = (viewers_[v].eye.head<2>() - le.anchor).norm(); d < nearest) nearest = d, le.viewer = static_cast<int>(v);
    le.facing = le.viewer >= 0 ? layout::facing_towards(le.anchor, viewers_[static_cast<size_t>(le.viewer)].eye) : 0.0f;
    le.alpha_min = le.facing - 25 * kDeg;
    le.alpha_max = le.facing + 25 * kDeg;
    le.priority = e.priority;
    const auto touched = touched_at_.find(e.id);
    le.pinned = e.pinned || (touched != touched_at_.end() && t - touched->second <= cfg_.hold_touched_s);  // not moved under a finger
    f.elements.push_back(le);
    anchors3.push_back(a);
    sources.push_back(&e);
  }
  layout::CostMap cost_map(grid_, f.P, f.obstacles);
  cost_map.set_hidden(f.hidden);
  cost_map.set_viewers(viewers_);  // their arms when they touch their elements
  f.layout = layout_.update(cost_map, f.elements, {body, t});  // an element under a lasting hand moves out

  // 7. Render: objects at their predicted pose with their looks, context layers clipped by their
  // maximum-space contour, elements with leader lines, touch dots.
  render::RenderScene& scene = f.scene;
  scene = {};
  scene.time_s = t;
  f.context_clips.clear();
  std::map<int, Pose> drawn;
  for (const auto& o : af.objects) {
    const auto m = meshes_.find(o.model);
    if (m == meshes_.end()) continue;
    render::MotionEstimator& me = motion_[o.id];
    me.add(o.T_table_object, t);
    const render::Motion mo = me.motion();
    render::RenderObject ro;
    ro.mesh = m->second;
    ro.T_table_object = o.T_table_object;
    ro.velocity = mo.velocity;
    ro.yaw_rate = mo.yaw_rate;
    const ObjectLook* look = nullptr;
    for (const auto& l : f.app.looks)
      if (l.object_id == o.id) look = &l;
    if (look && look->texture) {
      ro.texture = look->texture;
      if (m->second->uv.size() != m->second->vertices.size()) {
        const int key = db_.find(o.model);
        auto& uv = uv_cache_[key];
        if (uv.empty()) uv = render::top_view_uv(*m->second);
        ro.uv = uv;
      }
    }
    if (look && !look->triangle_colours.empty()) ro.triangle_colours = look->triangle_colours;
    scene.objects.push_back(ro);
    drawn[o.id] = renderer_->drawn_pose(ro);
    if (look && look->context) {
      auto [it, fresh] = max_space_.try_emplace(o.id, cfg_.max_space);
      (void)fresh;
      const surface::MaxSpaceLayer& ms = it->second.update(pm, footprint(*m->second, o.T_table_object, 0.0f));
      if (ms.ok) {
        // The largest outer loop (the renderer's clip is one polygon, even-odd).
        const surface::BezierLoop* best = nullptr;
        double best_area = 0;
        for (const auto& loop : ms.outline) {
          if (loop.hole) continue;
          const auto s = loop.sample(6);
          double a = 0;
          for (size_t k = 0; k < s.size(); ++k) {
            const auto& p = s[k];
            const auto& q = s[(k + 1) % s.size()];
            a += p.x() * q.y() - q.x() * p.y();
          }
          if (std::abs(a) > best_area) best_area = std::abs(a), best = &loop;
        }
        if (best) {
          render::RenderLayer layer;
          const Pose& T = drawn[o.id];
          layer.placement.centre = (T * m->second->bounds().center()).head<2>();
          layer.placement.size_m = look->context_size;
          layer.placement.angle = yaw_of(T);
          layer.placement.image = look->context;
          layer.placement.colour = {255, 255, 255, 150};
          layer.clip = best->sample(6);
          // The contour was found at the measured pose: carry it to the drawn one.
          const Pose delta = T * o.T_table_object.inverse();
          for (auto& p : layer.clip) p = (delta * Eigen::Vector3f(p.x(), p.y(), 0)).head<2>();
          f.context_clips.push_back(layer.clip);
          scene.layers.push_back(layer);
        }
      }
    }
  }
  shown_.clear();
  for (size_t k = 0; k < f.layout.elements.size(); ++k) {
    const layout::PlacedElement& pe = f.layout.elements[k];
    if (!pe.visible()) continue;
    const AppElement& src = *sources[k];
    render::RenderQuad q;
    q.centre = pe.pose.centre();
    q.size_m = Eigen::Vector2f(f.elements[k].width, f.elements[k].height) * pe.pose.s;
    q.angle = pe.pose.alpha;
    q.image = src.image;
    if (src.leader) {
      // The anchor as drawn: on the object at its predicted pose.
      Eigen::Vector3f b = anchors3[k];
      if (src.object_id && drawn.count(src.object_id)) b = drawn[src.object_id] * src.anchor;
      const Eigen::Vector2f a = layout::leader_end(layout::element_rect(f.elements[k], pe.pose), b.head<2>());
      q.leader = render::RenderLine{{a.x(), a.y(), 0}, b, 0.0025f, {255, 255, 255, 255}};
    }
    scene.quads.push_back(q);
    shown_.push_back({pe.id, q.centre, q.size_m, q.angle});
  }
  f.shown = shown_;
  for (const auto& e : f.touches)
    if (e.phase != touch::TouchPhase::up) scene.dots.push_back({e.position_table, 0.006f, {255, 255, 255, 255}});
  renderer_->render(scene);
  projector_image_ = renderer_->read_rgb();
  f.projector = projector_image_;
  // 8. The light reaches the table: the next frame's colour camera sees it.
  sim_.set_projector_image(projector_image_);

  // 9. What the seated user sees, `latency` after the measurement, in bands on several threads.
  f.user_view = {};
  if (cfg_.view_width > 0 && cfg_.view_height > 0) {
    const int bands = std::clamp(cfg_.view_threads, 1, 8);
    const double t_view = t + cfg_.renderer.latency_s;
    const sim::SceneOverrides ov_view = overrides(t_view);
    std::vector<std::future<ColorImage>> parts;
    std::vector<int> rows;
    for (int b = 0; b < bands; ++b) {
      const int y0 = eye_.height * b / bands, y1 = eye_.height * (b + 1) / bands;
      CameraModel band = eye_;
      band.height = y1 - y0;
      band.cy = eye_.cy - y0;
      rows.push_back(y0);
      parts.push_back(std::async(std::launch::async, [this, band, t_view, &ov_view] { return sim_.view(band, T_table_eye_, t_view, ov_view); }));
    }
    f.user_view = ColorImage(eye_.width, eye_.height);
    for (int b = 0; b < bands; ++b) {
      const ColorImage part = parts[static_cast<size_t>(b)].get();
      std::copy(part.data.begin(), part.data.end(), f.user_view.data.begin() + static_cast<std::ptrdiff_t>(rows[static_cast<size_t>(b)]) * eye_.width);
    }
  }
  return f;
}

}  // namespace flowput::apps
