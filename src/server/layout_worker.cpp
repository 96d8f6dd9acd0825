#include "server/layout_worker.hpp"
#include "server/thread_priority.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <utility>

#include "core/error.hpp"

namespace flowput::server {

namespace {

using Clock = std::chrono::steady_clock;

std::vector<cv::Point> to_cells(const surface::TableGrid& g, const std::vector<Eigen::Vector2f>& pts) {
  std::vector<cv::Point> out;
  out.reserve(pts.size());
  for (const Eigen::Vector2f& p : pts) {
    const Eigen::Vector2f c = g.to_cell(p);
    out.emplace_back(static_cast<int>(std::floor(c.x())), static_cast<int>(std::floor(c.y())));
  }
  return out;
}

}  // namespace

LayoutWorker::LayoutWorker(SceneState& scene, LayoutWorkerConfig cfg)
    : scene_(scene), cfg_(std::move(cfg)), layout_(cfg_.layout), projector_mask_(cfg_.sight), held_(cfg_.hold) {
  held_.set_tall(cfg_.sight.min_height);
  if (cfg_.projector) outside_ = layout::outside_projector(cfg_.grid, cfg_.projector->model, cfg_.projector->T_table_projector);
}

LayoutWorker::~LayoutWorker() { stop(); }

void LayoutWorker::start() {
  if (thread_.joinable()) return;
  stop_ = false;
  thread_ = std::thread([this] { loop(); });
}

void LayoutWorker::stop() {
  stop_ = true;
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void LayoutWorker::add_model(int model_id, const TriangleMesh& mesh) {
  auto m = std::make_shared<const TriangleMesh>(mesh);
  std::lock_guard lock(mutex_);
  meshes_[model_id] = std::move(m);
}

std::shared_ptr<const TriangleMesh> LayoutWorker::mesh(int model_id) const {
  std::lock_guard lock(mutex_);
  const auto it = meshes_.find(model_id);
  return it == meshes_.end() ? nullptr : it->second;
}

std::shared_ptr<const FrameSnapshot> LayoutWorker::latest() const {
  std::lock_guard lock(mutex_);
  return latest_;
}

void LayoutWorker::offer(sensor::SensorFrame& f, const Pose& T_table_camera, std::int64_t frame, double time_s, std::vector<ObjectInfo> objects,
                         std::vector<Eigen::Vector3f> body_points, std::span<const float> table_height) {
  if (!want_.exchange(false)) return;
  auto s = std::make_shared<FrameSnapshot>();
  s->frame = frame;
  s->time_s = time_s;
  s->camera = f.camera;
  s->T_table_camera = T_table_camera;
  s->table_height.assign(table_height.begin(), table_height.end());
  // exchange, not move: a moved-from image keeps its width and height without pixels, and a
  // source refilling `f` would take it for allocated.
  s->depth = std::exchange(f.depth, {});
  s->color = std::exchange(f.color, {});
  s->ir = std::exchange(f.ir, {});
  s->objects = std::move(objects);
  s->body_points = std::move(body_points);
  s->offered_at = Clock::now();
  {
    std::lock_guard lock(mutex_);
    snapshot_.swap(s);
  }
  cv_.notify_all();
  // `s` (a snapshot the worker never took, if any) is freed here, outside the lock.
}

bool LayoutWorker::wait_for_updates(std::uint64_t n, double timeout_s) const {
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < end) {
    if (scene_.layout().updates >= n) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return scene_.layout().updates >= n;
}

void LayoutWorker::loop() {
  BackgroundReport idle;
  idle.running = true;
  if (const std::string why = set_this_thread_nice(cfg_.nice); !why.empty()) idle.error = "the background thread's niceness: " + why;
  scene_.set_background(idle);
  auto last_update = Clock::now() - std::chrono::hours(1);
  std::shared_ptr<const FrameSnapshot> current;
  while (!stop_) {
    std::shared_ptr<FrameSnapshot> fresh;
    {
      std::unique_lock lock(mutex_);
      cv_.wait_for(lock, std::chrono::milliseconds(20), [&] { return snapshot_ != nullptr || stop_.load(); });
      fresh.swap(snapshot_);
      if (fresh) latest_ = fresh;
    }
    if (stop_) break;
    if (fresh) current = fresh;
    const bool elements_changed = scene_.elements_version() != seen_elements_version_;
    const bool period_passed = Clock::now() - last_update >= std::chrono::duration<double>(cfg_.period_s);
    if (!current || (!fresh && !elements_changed)) {
      if (period_passed) want_ = true;
      continue;
    }
    if (!period_passed && !elements_changed) {
      want_ = true;
      continue;
    }
    try {
      update(*current);
    } catch (const std::exception& e) {
      BackgroundReport r = scene_.background();
      r.running = true;
      r.error = e.what();
      scene_.set_background(r);
    }
    last_update = Clock::now();
    want_ = true;
  }
  BackgroundReport r = scene_.background();
  r.running = false;
  scene_.set_background(r);
}

cv::Mat1b LayoutWorker::footprints(const std::vector<ObjectInfo>& objects, std::map<int, std::vector<Eigen::Vector2f>>* hulls) const {
  const surface::TableGrid& g = cfg_.grid;
  cv::Mat1b out(g.rows, g.cols, std::uint8_t{0});
  for (const ObjectInfo& o : objects) {
    const auto m = mesh(o.model_id);
    if (!m || m->vertices.empty()) continue;
    const size_t step = std::max<size_t>(1, m->vertices.size() / static_cast<size_t>(std::max(1, cfg_.max_footprint_vertices)));
    std::vector<cv::Point2f> pts;
    for (size_t i = 0; i < m->vertices.size(); i += step) {
      const Eigen::Vector3f p = o.T_table_object * m->vertices[i];
      pts.emplace_back(p.x(), p.y());
    }
    std::vector<cv::Point2f> hull;
    cv::convexHull(pts, hull);
    std::vector<Eigen::Vector2f> poly;
    for (const cv::Point2f& p : hull) poly.emplace_back(p.x, p.y);
    if (hulls) (*hulls)[o.object_id] = poly;
    const std::vector<cv::Point> cells = to_cells(g, poly);
    if (cells.size() >= 3) cv::fillConvexPoly(out, cells, cv::Scalar(255));
  }
  const int r = static_cast<int>(std::ceil(cfg_.footprint_margin / g.cell));
  if (r > 0) cv::dilate(out, out, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * r + 1, 2 * r + 1}));
  return out;
}

namespace {

// How far from `a` along the unit direction `d` the convex polygon's outline is (the farthest
// crossing of the ray with an edge; 0 when the ray crosses none).
float reach_along(const std::vector<Eigen::Vector2f>& poly, const Eigen::Vector2f& a, const Eigen::Vector2f& d) {
  float best = 0;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2f p = poly[i], q = poly[(i + 1) % poly.size()], e = q - p;
    const float den = d.x() * e.y() - d.y() * e.x();
    if (std::abs(den) < 1e-12f) continue;
    const Eigen::Vector2f w = p - a;
    const float t = (w.x() * e.y() - w.y() * e.x()) / den, u = (w.x() * d.y() - w.y() * d.x()) / den;
    if (u >= 0 && u <= 1 && t > best) best = t;
  }
  return best;
}

}  // namespace

std::vector<cv::Mat1b> LayoutWorker::sight(const cv::Mat1f& heights, const std::vector<layout::Viewer>& viewers, cv::Mat1b& obstacles,
                                            surface::ProjectabilityMap& pm) {
  const surface::TableGrid& g = cfg_.grid;
  const cv::Mat1b* shadow = nullptr;
  if (cfg_.projector) {
    // Not projectable: the projector's shadow and the table beyond its image (obstacle, P = 255).
    shadow = &projector_mask_.update(g, heights, cfg_.projector->T_table_projector.translation());
    sight_masks_ += 1;
    sight_incremental_ += !projector_mask_.stats().full;
    cv::Mat1b unlit = *shadow | outside_;
    obstacles.setTo(255, unlit);
    cv::Mat1b P = pm.P.clone();
    P.setTo(255, unlit);
    pm.P = P;
  }
  viewer_masks_.resize(viewers.size(), layout::HiddenMask(cfg_.sight));
  std::vector<cv::Mat1b> hidden;
  hidden.reserve(viewers.size());
  for (size_t i = 0; i < viewers.size(); ++i) {
    hidden.push_back(viewer_masks_[i].update(g, heights, viewers[i].eye));  // shares the mask
    sight_masks_ += 1;
    sight_incremental_ += !viewer_masks_[i].stats().full;
  }
  if (sight_listener_) sight_listener_({heights, shadow, cfg_.projector ? &outside_ : nullptr, viewers, viewer_masks_});
  return hidden;
}

void LayoutWorker::update(const FrameSnapshot& s) {
  const auto t0 = Clock::now();
  const surface::TableGrid& g = cfg_.grid;
  BackgroundReport rep;
  rep.running = true;
  rep.frame = s.frame;

  // 1. Table map.
  const CameraModel& mc = mapper_ ? mapper_->camera() : s.camera;
  if (!mapper_ || mc.width != s.camera.width || mc.height != s.camera.height || mc.fx != s.camera.fx || mc.fy != s.camera.fy ||
      mc.cx != s.camera.cx || mc.cy != s.camera.cy || translation_distance(mapper_T_, s.T_table_camera) > 1e-3f ||
      rotation_distance(mapper_T_, s.T_table_camera) > 2e-3f) {
    mapper_ = std::make_unique<surface::TableMapper>(g, s.camera, s.T_table_camera, cfg_.map);
    mapper_T_ = s.T_table_camera;
    sigma_ = layout::range_sigma(g, s.T_table_camera.translation(), [this](float z) { return cfg_.depth_sigma(z); });
  }
  const ColorImage* color = &s.color;
  if (s.color.empty() || s.color.width != s.depth.width || s.color.height != s.depth.height) {
    if (grey_.width != s.depth.width || grey_.height != s.depth.height) grey_ = ColorImage(s.depth.width, s.depth.height, Rgb8{200, 200, 200});
    color = &grey_;
    rep.error = "the source has no colour image: projectability from depth only";
  }
  const IrImage no_ir;
  const IrImage& ir = s.ir.width == s.depth.width && s.ir.height == s.depth.height ? s.ir : no_ir;
  const bool model_fits = s.table_height.size() == s.depth.data.size();  // a camera change while the model relearns: the plane
  mapper_->build(s.depth, *color, ir, tmap_, model_fits ? std::span<const float>(s.table_height) : std::span<const float>());
  const auto t1 = Clock::now();
  rep.map_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();

  // 2. Projectability, with what is projected now: the elements' last placements and the layers.
  const std::vector<ElementSpec> elements = scene_.elements();
  seen_elements_version_ = scene_.elements_version();
  cv::Mat1b projected(g.rows, g.cols, std::uint8_t{0});
  for (const Placement& p : last_placements_) {
    if (!p.visible) continue;
    const auto e = std::find_if(elements.begin(), elements.end(), [&](const ElementSpec& x) { return x.id == p.id; });
    if (e == elements.end()) continue;
    layout::Element le;
    le.width = e->size.x(), le.height = e->size.y();
    const layout::RotatedRect r = layout::element_rect(le, {p.centre.x(), p.centre.y(), p.scale, p.angle});
    const auto corners = r.corners();
    const std::vector<cv::Point> cells = to_cells(g, {corners.begin(), corners.end()});
    cv::fillConvexPoly(projected, cells, cv::Scalar(255));
  }
  for (const auto& [id, clip] : scene_.layer_clips()) {
    const std::vector<cv::Point> cells = to_cells(g, clip);
    if (cells.size() >= 3) cv::fillPoly(projected, std::vector<std::vector<cv::Point>>{cells}, cv::Scalar(255));
  }
  const std::uint64_t sv = scene_.surface_version();
  if (!cache_ || sv != cache_surface_version_) {
    // New weights: a new cache (its clean references start again from this frame).
    surface::ProjectabilityCacheConfig cc = cfg_.cache;
    cc.projectability = scene_.projectability();
    if (!cache_ || cc.projectability.w_smooth != cache_cfg_.w_smooth || cc.projectability.w_light != cache_cfg_.w_light ||
        cc.projectability.w_depth != cache_cfg_.w_depth || cc.projectability.w_user != cache_cfg_.w_user)
      cache_ = std::make_unique<surface::ProjectabilityCache>(cc);
    cache_cfg_ = cc.projectability;
    cache_surface_version_ = sv;
  }
  const cv::Mat1b mask = scene_.user_mask();
  surface::ProjectabilityMap pm = cache_->update(tmap_, projected, mask);  // shares the cache's images
  rep.stale_cells = cache_->stats().stale;
  // Hands and arms: their cells, and the table they hide from the camera, keep their former P.
  const cv::Mat1b body = surface::body_cells(cfg_.grid, s.body_points, s.T_table_camera.translation(), cfg_.body_margin);
  pm.P = body_P_.apply(pm.P, body);
  const auto t2 = Clock::now();
  rep.projectability_ms = std::chrono::duration<double, std::milli>(t2 - t1).count();

  // 3.–5. Obstacles (footprints, the projector's shadow), the viewers' sight, anchors, layout.
  std::map<int, std::vector<Eigen::Vector2f>> hulls;
  cv::Mat1b obstacles = footprints(s.objects, &hulls);
  // Lines of sight over the objects only: hands and arms are transient (§4.1.3) and cast none.
  // Over the held heights: the depth noise alone changes (almost) no column.
  cv::Mat1f measured = tmap_.height;
  if (!body.empty()) {
    measured = tmap_.height.clone();
    measured.setTo(0.0f, body);
  }
  const cv::Mat1f& heights = held_.update(measured, sigma_);
  const std::vector<layout::Viewer> viewers = scene_.viewers();
  const std::vector<cv::Mat1b> hidden = sight(heights, viewers, obstacles, pm);
  rep.sight_masks = sight_masks_;
  rep.sight_incremental = sight_incremental_;
  rep.held_changed = held_.stats().changed_tall;
  auto viewer_of = [&](const std::string& name) -> int {  // index into viewers, −1 = none, −2 = unknown
    if (name == "none") return -1;
    if (name.empty()) return 0;
    for (size_t i = 0; i < viewers.size(); ++i)
      if (viewers[i].name == name) return static_cast<int>(i);
    return -2;
  };
  std::map<int, const ObjectInfo*> tracked;
  for (const ObjectInfo& o : s.objects) tracked[o.object_id] = &o;
  std::erase_if(anchor_seen_, [&](const auto& kv) {
    return std::none_of(elements.begin(), elements.end(), [&](const ElementSpec& e) { return e.id == kv.first; });
  });
  std::vector<layout::Element> les;
  std::vector<size_t> le_of;  // per layout element: index into elements
  std::vector<Placement> out(elements.size());
  const std::uint64_t update_no = updates_ + 1;
  for (const auto& [id, anchor] : scene_.take_moved_pinned()) {
    Eigen::Vector2f a = anchor.point.head<2>();
    if (anchor.object_id > 0) {
      if (!tracked.count(anchor.object_id)) continue;
      a = (tracked[anchor.object_id]->T_table_object * anchor.point).head<2>();
    }
    layout_.drag(id, a);
  }
  for (size_t k = 0; k < elements.size(); ++k) {
    const ElementSpec& e = elements[k];
    Placement& p = out[k];
    p.id = e.id;
    p.layout_update = update_no;
    Eigen::Vector2f a = e.anchor.point.head<2>();
    if (e.anchor.object_id > 0) {
      const auto it = tracked.find(e.anchor.object_id);
      auto& seen = anchor_seen_[e.id];
      if (seen.first != e.anchor.object_id) seen = {e.anchor.object_id, Clock::now()};
      if (it == tracked.end() && s.offered_at < seen.second) {
        // The frame was handed over before this anchor was seen: the object may have been
        // recognised after it (the element was put on its recognition while the worker was busy).
        // As it was (its last placement, or pending) until an update on a later frame.
        const auto last = std::find_if(last_placements_.begin(), last_placements_.end(), [&](const Placement& q) { return q.id == e.id; });
        if (last != last_placements_.end()) p = *last;
        continue;
      }
      if (it == tracked.end()) {
        p.status = "hidden";
        p.reason = "its object " + std::to_string(e.anchor.object_id) + " is not tracked now";
        continue;
      }
      a = (it->second->T_table_object * e.anchor.point).head<2>();
    }
    p.anchor_table = a;
    const int viewer = viewer_of(e.viewer);
    if (viewer == -2) {
      p.status = "hidden";
      p.reason = "its viewer '" + e.viewer + "' is not at the table (SetViewers)";
      continue;
    }
    layout::Element le;
    le.id = e.id;
    le.width = e.size.x(), le.height = e.size.y();
    le.anchor = a;
    le.s_min = static_cast<float>(e.min_scale);
    le.preferred_scale = 1;
    le.s_max = 1;
    le.viewer = viewer;
    le.facing = viewer >= 0 ? layout::facing_towards(a, viewers[static_cast<size_t>(viewer)].eye) : e.facing;
    if (e.dock != layout::DockSide::none) {
      // As seen from its viewer (the first one when it has none); the reach is the object's
      // outline along that direction, grown like its obstacle.
      const Eigen::Vector3f& eye = viewers[static_cast<size_t>(std::max(0, viewer))].eye;
      le.dock_dir = layout::dock_direction(e.dock, a, eye);
      const auto hull = hulls.find(e.anchor.object_id);
      le.dock_reach = (hull != hulls.end() ? reach_along(hull->second, a, le.dock_dir) : 0.0f) + cfg_.footprint_margin;
    }
    le.alpha_min = le.facing - std::numbers::pi_v<float> / 4;
    le.alpha_max = le.facing + std::numbers::pi_v<float> / 4;
    le.w_P = static_cast<float>(e.w_projectability);
    le.w_pos = static_cast<float>(e.w_distance);
    le.w_angle = static_cast<float>(e.w_facing);
    le.w_stability = static_cast<float>(e.w_stability);
    le.priority = e.priority;
    le.pinned = e.pinned || scene_.touched_within(e.id, cfg_.hold_touched_s);
    les.push_back(le);
    le_of.push_back(k);
  }
  layout::CostMap cmap(g, pm.P, obstacles);
  cmap.set_hidden(hidden);
  cmap.set_viewers(viewers);  // their arms when they touch their elements
  // The hands and arms present now: an element under them for LayoutConfig::cover_hold_s moves out.
  const layout::LayoutResult lr = layout_.update(cmap, les, {body, s.time_s});
  for (size_t j = 0; j < lr.elements.size(); ++j) {
    const layout::PlacedElement& pe = lr.elements[j];
    const ElementSpec& e = elements[le_of[j]];
    Placement& p = out[le_of[j]];
    p.status = layout::to_string(pe.status);
    p.reason = pe.reason;
    if (pe.status == layout::ElementStatus::pinned && !e.pinned) p.status = "placed", p.reason = "held while touched";
    p.visible = pe.visible();
    p.centre = pe.pose.centre();
    p.angle = pe.pose.alpha;
    p.scale = pe.pose.s;
    if (p.visible && e.max_distance > 0 && !e.pinned && (p.centre - p.anchor_table).norm() > e.max_distance) {
      p.visible = false;
      p.status = "hidden";
      p.reason = "no room within max_distance " + std::to_string(e.max_distance) + " m of its anchor";
    }
    if (p.visible && pe.on_bad_surface && p.reason.empty()) p.reason = "on bad surface (no better place)";
  }
  const auto t3 = Clock::now();
  rep.layout_ms = std::chrono::duration<double, std::milli>(t3 - t2).count();

  // 6. Maximum-space layers of the objects with a context layer.
  std::map<int, std::vector<Eigen::Vector2f>> clips;
  for (const auto& [key, c] : scene_.contents()) {
    if (key <= 0 || !c.layer || !hulls.count(key)) continue;
    const surface::MaxSpaceLayer& layer = max_space_.try_emplace(key, cfg_.max_space).first->second.update(pm, hulls[key]);
    if (!layer.ok) continue;
    size_t best = layer.outline.size();
    for (size_t i = 0; i < layer.outline.size(); ++i)
      if (!layer.outline[i].hole && (best == layer.outline.size() || layer.outline[i].points.size() > layer.outline[best].points.size())) best = i;
    if (best < layer.outline.size()) clips[key] = layer.outline[best].sample(8);
  }
  for (auto it = max_space_.begin(); it != max_space_.end();)
    it = clips.count(it->first) || hulls.count(it->first) ? std::next(it) : max_space_.erase(it);
  const auto t4 = Clock::now();
  rep.max_space_ms = std::chrono::duration<double, std::milli>(t4 - t3).count();

  // 7. Publish.
  updates_ = update_no;
  rep.updates = updates_;
  rep.total_ms = std::chrono::duration<double, std::milli>(t4 - t0).count();
  recent_total_.push_back(rep.total_ms);
  if (recent_total_.size() > 100) recent_total_.erase(recent_total_.begin());
  std::vector<double> sorted = recent_total_;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
  rep.median_total_ms = sorted[sorted.size() / 2];
  rep.elements = elements.size();
  rep.hidden = static_cast<size_t>(std::count_if(out.begin(), out.end(), [](const Placement& p) { return !p.visible; }));
  rep.layout_status = les.empty() ? "ok" : layout::to_string(lr.status);
  rep.seconds_since_update = 0;
  last_placements_ = out;
  scene_.publish(std::move(out), updates_, rep.layout_status, pm.P.clone(), std::move(clips), rep);
  layout_events(s, last_placements_);
}

void LayoutWorker::layout_events(const FrameSnapshot& s, const std::vector<Placement>& placements) {
  if (!listener_) return;
  constexpr float kMove = 0.001f, kTurn = 0.0087f, kScale = 0.005f;  // metres, radians (0.5°), share
  std::vector<Event> events;
  const std::int64_t now = unix_now_ns();
  auto event = [&](const ElementLayoutInfo& l) {
    Event e;
    e.kind = EventKind::element_layout;
    e.frame = s.frame;
    e.time_s = s.time_s;
    e.ready_unix_ns = now;
    e.layout = l;
    events.push_back(std::move(e));
  };
  std::map<std::string, ElementLayoutInfo> now_sent;
  for (const Placement& p : placements) {
    if (p.status == "pending") continue;
    ElementLayoutInfo l;
    l.element_id = p.id;
    l.centre = p.centre;
    l.angle = p.angle;
    l.scale = p.scale;
    l.visible = p.visible;
    l.status = p.status;
    l.reason = p.reason;
    l.layout_update = p.layout_update;
    const auto last = sent_.find(p.id);
    const bool changed = last == sent_.end() || last->second.visible != l.visible || last->second.status != l.status ||
                         (l.visible && ((last->second.centre - l.centre).norm() > kMove || std::abs(last->second.angle - l.angle) > kTurn ||
                                        std::abs(last->second.scale - l.scale) > kScale));
    if (changed) event(l);
    now_sent[p.id] = changed || last == sent_.end() ? l : last->second;
  }
  for (const auto& [id, l] : sent_)
    if (!now_sent.count(id)) {
      ElementLayoutInfo gone;
      gone.element_id = id;
      gone.status = "removed";
      gone.layout_update = updates_;
      event(gone);
    }
  sent_ = std::move(now_sent);
  if (!events.empty()) listener_(std::move(events));
}

}  // namespace flowput::server
