#include "slide.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <span>
#include <vector>

#include "layout/costs.hpp"
#include "layout/layout.hpp"
#include "layout/picture.hpp"
#include "perception/table_model.hpp"
#include "sim/scenario.hpp"
#include "sim/simulator.hpp"
#include "surface/map_image.hpp"
#include "surface/projectability_cache.hpp"
#include "surface/table_map.hpp"

namespace flowput::bench {

namespace {

using layout::Element;
using layout::RotatedRect;

constexpr float kDocW = 0.148f, kDocH = 0.21f;               // A5, long side along y
constexpr float kDocMargin = std::min(0.02f, 0.12f * kDocW);  // paste_document's blank margin
constexpr float kFromX = 0.24f, kToX = 0.0f;                  // the document's centre slides along y = 0

std::string scenario_yaml(const SlideConfig& cfg) {
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "name: slide_document\nframes: %d\ntable:\n  size: [1.6, 1.0]\n  base: white\n  items:\n"
                "    - {kind: document, size: [%.3f, %.3f], path: {waypoints: [[%.3f, 0.0], [%.3f, 0.0]], speed: %.3f, start: %.3f}}\n",
                cfg.frames, static_cast<double>(kDocW), static_cast<double>(kDocH), static_cast<double>(kFromX),
                static_cast<double>(kToX), static_cast<double>(cfg.speed), static_cast<double>(cfg.start_s));
  return buf;
}

// The printed part of the document (inside its blank margin) and the whole sheet, at a pose.
RotatedRect printed(const Eigen::Vector3f& q) { return {q.head<2>(), 0.5f * kDocW - kDocMargin, 0.5f * kDocH - kDocMargin, q.z()}; }
RotatedRect sheet(const Eigen::Vector3f& q) { return {q.head<2>(), 0.5f * kDocW, 0.5f * kDocH, q.z()}; }

bool inside(const RotatedRect& r, const Eigen::Vector2f& p) {
  const Eigen::Vector2f d = p - r.centre;
  const float c = std::cos(r.alpha), s = std::sin(r.alpha);
  return std::abs(c * d.x() + s * d.y()) <= r.half_w && std::abs(-s * d.x() + c * d.y()) <= r.half_h;
}

cv::Mat1b rect_mask(const surface::TableGrid& g, const RotatedRect& r) {
  cv::Mat1b m = cv::Mat1b::zeros(g.rows, g.cols);
  std::vector<cv::Point> poly;
  for (const auto& p : r.corners()) {
    const Eigen::Vector2f q = g.to_cell(p);
    poly.emplace_back(static_cast<int>(std::lround(q.x())), static_cast<int>(std::lround(q.y())));
  }
  cv::fillPoly(m, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(255));
  return m;
}

double mean_in(const cv::Mat1b& P, const cv::Mat1b& mask) {
  const int n = cv::countNonZero(mask);
  return n ? cv::mean(P, mask)[0] : 0.0;
}

}  // namespace

SlideResult run_slide(const SlideConfig& cfg) {
  sim::Simulator sim(sim::parse_scenario(scenario_yaml(cfg), "slide_document"));
  const surface::TableGrid grid = surface::TableGrid::covering(-0.40f, -0.30f, 0.40f, 0.30f);
  // The table as perception models it (learned from the first 10 frames: nothing projected yet,
  // the document waiting at its start; the recorded pose refined onto it), as the server's layout
  // worker maps it: a warped or drifting table (the real_desk preset) is then bare table.
  perception::TableModel table(sim.depth_camera());
  std::optional<Pose> T_table_camera = sim.T_table_camera();
  {
    std::vector<DepthImage> empty;
    for (int k = 0; k < table.config().learn_frames; ++k) empty.push_back(sim.frame(k).depth);
    table.learn(empty, T_table_camera);
  }
  const std::span<const float> table_height = table.status().ok && T_table_camera ? table.heights() : std::span<const float>();
  surface::TableMapper mapper(grid, sim.depth_camera(), T_table_camera.value_or(sim.T_table_camera()));
  surface::ProjectabilityCache cache;

  std::vector<Element> elements(2);
  elements[0].id = "photo";
  elements[0].width = 0.12f;
  elements[0].height = 0.09f;
  elements[0].anchor = {0.0f, 0.0f};
  elements[0].priority = 1;
  elements[1].id = "label";
  elements[1].width = 0.08f;
  elements[1].height = 0.04f;
  elements[1].anchor = {-0.22f, 0.16f};
  layout::LayoutConfig lc;
  lc.time_budget_ms = 500;  // generous: the shared machine's load must not cut the work short (determinism)
  layout::Layout lay(lc);

  // Per projector pixel, where its ray meets the table (for drawing the projector image).
  const CameraModel& pc = sim.projector_camera();
  const Pose& T_tp = sim.T_table_projector();
  std::vector<Eigen::Vector2f> table_xy(static_cast<size_t>(pc.width) * pc.height, Eigen::Vector2f(1e9f, 1e9f));
  for (int v = 0; v < pc.height; ++v)
    for (int u = 0; u < pc.width; ++u) {
      const Eigen::Vector3f d = T_tp.linear() * pc.pixel_ray(u, v).cast<float>(), o = T_tp.translation();
      if (d.z() < 0) table_xy[static_cast<size_t>(v) * pc.width + u] = (o + d * (-o.z() / d.z())).head<2>();
    }
  // The projector image for the shown poses: a colourful photo, a white label with dark bars.
  auto projector_image = [&](const std::vector<RotatedRect>& shown) {
    ColorImage img(pc.width, pc.height, Rgb8{0, 0, 0});
    for (size_t i = 0; i < table_xy.size(); ++i) {
      const Eigen::Vector2f& p = table_xy[i];
      for (size_t k = 0; k < shown.size(); ++k) {
        if (!inside(shown[k], p)) continue;
        const Eigen::Vector2f d = p - shown[k].centre;
        if (k == 0)
          img.data[i] = Rgb8{static_cast<std::uint8_t>(std::clamp(128.0f + 1500.0f * d.x(), 0.0f, 255.0f)),
                             static_cast<std::uint8_t>(std::clamp(128.0f + 1500.0f * d.y(), 0.0f, 255.0f)),
                             static_cast<std::uint8_t>(std::fmod(std::abs(d.x() + d.y()), 0.02f) < 0.01f ? 230 : 60)};
        else
          img.data[i] = std::fmod(std::abs(d.y()), 0.01f) < 0.004f ? Rgb8{30, 30, 30} : Rgb8{240, 240, 240};
        break;
      }
    }
    return img;
  };

  // Ground truth of the ink: the document's own texture (as the simulator draws it), its IR
  // reflectance below 128 (toner ≈ 25, paper ≈ 235).
  const sim::TableTextureSpec& ts = sim.scenario().table.texture;
  const sim::SurfaceTexture doc_tex = sim::make_item_texture(ts, 0);
  const sim::TableTextureSpec::Item& doc_item = ts.items.at(0);
  // Ink under a rectangle at the document's pose [m²], on a 1 mm raster of the rectangle.
  auto ink_under = [&](const RotatedRect& e, const Eigen::Vector3f& q) {
    const float step = 0.001f;
    const Eigen::Vector2f u(std::cos(e.alpha), std::sin(e.alpha)), v(-u.y(), u.x());
    const float c = std::cos(q.z()), sn = std::sin(q.z());
    int n = 0;
    for (float a = -e.half_w + 0.5f * step; a < e.half_w; a += step)
      for (float b = -e.half_h + 0.5f * step; b < e.half_h; b += step) {
        const Eigen::Vector2f d = e.centre + a * u + b * v - q.head<2>();
        const Eigen::Vector2f local(c * d.x() + sn * d.y(), -sn * d.x() + c * d.y());
        if (sim::item_covers(doc_item, local) && doc_tex.sample_ir(local.x(), local.y()) < 128) ++n;
      }
    return n * static_cast<double>(step) * step;
  };

  SlideResult res;
  std::vector<RotatedRect> shown;  // what the projector shows this frame (the last update's poses)
  std::vector<Eigen::Vector2f> last_centre;
  bool arrived = false;  // the document's sheet has reached a projected element (grown by 1 cm)
  int run = 0;
  BopFrame f;
  surface::TableMap tm;
  std::vector<surface::Panel> panels;
  int picture_after = -1;
  cv::Mat3b colour_before, layout_before;
  for (int k = 0; k < cfg.frames; ++k) {
    cv::Mat1b projected;
    if (!shown.empty()) {
      const ColorImage img = projector_image(shown);
      projected = surface::projector_footprint(grid, pc, T_tp, img);
      sim.set_projector_image(img);
    }
    sim.frame(k, f);
    mapper.build(f.depth, f.rgb, f.ir, tm, table_height);
    const surface::ProjectabilityMap& pm = cache.update(tm, projected);
    // The cache's stale cells (IR changed under the projection, not yet seen clean) are no-go
    // for the layout, as the cache asks: an element on them must move off at once.
    const layout::CostMap map(grid, pm.P, cache.stale());
    const layout::LayoutResult r = lay.update(map, elements);
    const Eigen::Vector3f doc = sim.state_at(k / static_cast<double>(sim.scenario().fps)).texture_items.at(0);

    std::vector<RotatedRect> now;
    for (size_t i = 0; i < elements.size(); ++i) now.push_back(layout::element_rect(elements[i], r.elements[i].pose));
    for (const RotatedRect& e : now) {
      RotatedRect grown = e;
      grown.half_w += 0.01f;
      grown.half_h += 0.01f;
      if (layout::rects_intersect(grown, sheet(doc))) arrived = true;
    }
    double path = 0;
    if (!last_centre.empty()) {
      for (size_t i = 0; i < now.size(); ++i) {
        const double step = 1e3 * static_cast<double>((now[i].centre - last_centre[i]).norm());
        path += step;
        if (i == 1) res.label_path_mm += step;
      }
    }
    if (!arrived) {
      res.still_path_mm += path;
      ++res.frames_before;
      res.p_under_before = mean_in(pm.P, rect_mask(grid, now[0]));
      if (cfg.pictures) {
        colour_before = surface::color_image(tm);
        layout::PictureOptions po{2, true, rect_mask(grid, printed(doc))};
        layout_before = layout::draw_layout(layout::CostMap(grid, pm.P.clone(), cache.stale().clone()), elements, r, po);
      }
    }
    if (r.elements[0].moved) ++res.moves;
    // What the projector showed during this frame (the last update's poses) against where the
    // document is in this frame.
    const double overlap = shown.empty() ? 0.0 : ink_under(shown[0], doc);
    if (overlap > 0) {
      if (res.first_under < 0) {
        res.first_under = k;
        res.p_doc_when_under = mean_in(pm.P, rect_mask(grid, shown[0]) & rect_mask(grid, printed(doc)));
        if (cfg.pictures) {
          layout::PictureOptions po{2, true, rect_mask(grid, printed(doc))};
          panels.push_back({"3 frame " + std::to_string(k) + ": document slides under (colour camera)", surface::color_image(tm)});
          panels.push_back({"4 frame " + std::to_string(k) + ": cached P (IR changed: stale)",
                            layout::draw_layout(layout::CostMap(grid, pm.P.clone(), cache.stale().clone()), elements, r, po)});
        }
      }
      ++res.frames_under;
      res.longest_under = std::max(res.longest_under, ++run);
    } else {
      if (run > 0 && picture_after < 0) picture_after = k;
      run = 0;
    }
    if (cfg.pictures && (k == picture_after || (k == cfg.frames - 1 && picture_after < 0))) {
      layout::PictureOptions po{2, true, rect_mask(grid, printed(doc))};
      panels.push_back({"5 frame " + std::to_string(k) + ": the photo moved off", layout::draw_layout(layout::CostMap(grid, pm.P.clone(), cache.stale().clone()), elements, r, po)});
      picture_after = k;
    }
    if (k == cfg.frames - 1) {
      res.final_overlap_cm2 = 1e4 * overlap;
      if (cfg.pictures) {
        layout::PictureOptions po{2, true, rect_mask(grid, printed(doc))};
        panels.push_back({"6 frame " + std::to_string(k) + ": end (colour camera)", surface::color_image(tm)});
      }
    }
    shown = now;
    last_centre.clear();
    for (const RotatedRect& e : now) last_centre.push_back(e.centre);
  }
  if (cfg.pictures) {
    std::vector<surface::Panel> all{{"1 before: colour camera, photo projected", colour_before},
                                    {"2 before: layout on the cached P", layout_before}};
    for (auto& p : panels) all.push_back(std::move(p));
    std::erase_if(all, [](const surface::Panel& p) { return p.image.empty(); });
    res.picture = surface::panel_sheet(all, 3, 400);
  }
  return res;
}

}  // namespace flowput::bench
