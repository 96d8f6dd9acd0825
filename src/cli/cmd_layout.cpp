// flowput layout: places UI elements (§5.2) on the projectability map of one frame of a recorded
// scene and writes their poses and costs as JSON, and a picture in the manner of Fig. 5.
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <numbers>
#include <set>
#include <sstream>

#include "cli/commands.hpp"
#include "cli/cmd_layout_elements.hpp"
#include "core/angles.hpp"
#include "core/depth_cloud.hpp"
#include "core/error.hpp"
#include "io/bop_scene.hpp"
#include "layout/layout.hpp"
#include "layout/picture.hpp"
#include "perception/table_plane.hpp"
#include "surface/projectability.hpp"
#include "surface/table_map.hpp"

namespace flowput::cli {
namespace {


const char* kUsage =
    "usage: flowput layout --scene DIR --frame N --elements FILE.json [--out layout.json] [--png vis.png]\n"
    "                      [--area X0,Y0,X1,Y1] [--cell M]\n"
    "Builds the projectability map of frame N (from 0) of the BOP scene in DIR (surface module, default\n"
    "configs), places the elements of FILE.json on it (§5.2; format in docs/LAYOUT.md) and writes their\n"
    "poses, statuses and costs as JSON (stdout without --out) and a picture: P as a heat map (blue good,\n"
    "red bad), raised things outlined (they are obstacles), elements, anchors, leader lines.\n"
    "  --area   table-frame rectangle in metres (default -0.8,-0.5,0.8,0.5)\n"
    "  --cell   cell size in metres (default 0.002)\n"
    "Anchors are table-frame points, or an object of the scene's ground truth (\"anchor_object\": its\n"
    "name or obj_id) plus an optional offset. Everything raised more than 1 cm above the table is an\n"
    "obstacle (tangibles and 3D clutter are never covered).\n";


int run_layout(const std::vector<std::string>& args) {
  std::string dir, elements_file, out, png;
  long long frame = -1;
  std::vector<float> area{-0.8f, -0.5f, 0.8f, 0.5f};
  float cell = 0.002f;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--scene") dir = flag_value(args, i);
    else if (a == "--frame") frame = parse_int(flag_value(args, i), "--frame", 0, 1 << 30);
    else if (a == "--elements") elements_file = flag_value(args, i);
    else if (a == "--out") out = flag_value(args, i);
    else if (a == "--png") png = flag_value(args, i);
    else if (a == "--area") area = parse_floats(flag_value(args, i), "--area", 4);
    else if (a == "--cell") cell = parse_floats(flag_value(args, i), "--cell", 1)[0];
    else if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    } else throw UsageError("unexpected argument " + a + "\n" + kUsage);
  }
  if (dir.empty() || frame < 0 || elements_file.empty())
    throw UsageError(std::string("--scene, --frame and --elements are required\n") + kUsage);
  if (!(cell > 0) || !(area[2] > area[0]) || !(area[3] > area[1])) throw UsageError("--area must be X0<X1, Y0<Y1 and --cell > 0");

  const BopScene scene = BopScene::open(dir);
  if (static_cast<size_t>(frame) >= scene.num_frames())
    throw InputError(dir, "frame " + std::to_string(frame) + " does not exist (the scene has " + std::to_string(scene.num_frames()) + ")");
  const BopFrame f = scene.read_frame(static_cast<size_t>(frame));
  if (scene.info().color_camera)
    throw InputError(dir, "rgb/ comes from a separate colour camera; the table map needs colour registered to depth");
  Pose T_camera_table = scene.info().T_camera_table;
  if (T_camera_table.isApprox(Pose::Identity())) {
    const perception::TablePlaneFit fit = perception::fit_table_plane(depth_to_points(scene.read_frame(0).depth, f.camera), {});
    if (!fit.ok) throw InputError(dir, "no table plane in the scene file and none found in frame 0: " + fit.reason);
    T_camera_table = fit.T_camera_table;
  }
  const Pose T_table_camera = T_camera_table.inverse();
  std::ifstream elements_in(elements_file, std::ios::binary);
  if (!elements_in) throw InputError(elements_file, "cannot read the elements file");
  const std::string elements_text((std::istreambuf_iterator<char>(elements_in)), {});
  const ElementsFile parsed = parse_elements(elements_text, elements_file, f, scene.info(), T_table_camera);

  const surface::TableGrid grid = surface::TableGrid::covering(area[0], area[1], area[2], area[3], cell);
  const surface::TableMap tmap = surface::build_table_map(grid, f.depth, f.rgb, f.ir, f.camera, T_table_camera);
  const surface::ProjectabilityMap pm = surface::compute_projectability(tmap, {});
  // Obstacles: anything raised above 1 cm (tangibles, 3D clutter), grown by 2 cells.
  cv::Mat1b obstacles(grid.rows, grid.cols, std::uint8_t{0});
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.cols; ++c)
      if (std::isfinite(tmap.height(r, c)) && tmap.height(r, c) > 0.01f) obstacles(r, c) = 255;
  cv::dilate(obstacles, obstacles, cv::getStructuringElement(cv::MORPH_ELLIPSE, {5, 5}));
  const layout::CostMap map(grid, pm.P, obstacles);
  const layout::LayoutResult r = layout::place(map, parsed.elements, parsed.config);

  nlohmann::json j;
  j["status"] = layout::to_string(r.status);
  j["message"] = r.message;
  j["time_ms"] = r.time_ms;
  j["evaluations"] = r.evaluations;
  j["budget_exhausted"] = r.budget_exhausted;
  j["total_cost"] = r.total_cost;
  j["algorithm"] = layout::to_string(parsed.config.algorithm);
  j["elements"] = nlohmann::json::array();
  for (size_t i = 0; i < r.elements.size(); ++i) {
    const auto& pe = r.elements[i];
    nlohmann::json e{{"id", pe.id}, {"status", layout::to_string(pe.status)}, {"reason", pe.reason}};
    if (pe.visible()) {
      e["x_m"] = pe.pose.x;
      e["y_m"] = pe.pose.y;
      e["scale"] = pe.pose.s;
      e["angle_deg"] = pe.pose.alpha / kDegD;
      e["anchor_m"] = {parsed.elements[i].anchor.x(), parsed.elements[i].anchor.y()};
      e["on_bad_surface"] = pe.on_bad_surface;
      e["costs"] = {{"c_P", pe.costs.c_P}, {"c_pos", pe.costs.c_pos}, {"c_angle", pe.costs.c_angle}, {"c_scale", pe.costs.c_scale},
                    {"crossings", pe.costs.crossings}, {"weighted", pe.costs.weighted}, {"mean_P", pe.costs.coverage.mean_p}};
    }
    j["elements"].push_back(e);
  }
  if (out.empty()) {
    std::cout << j.dump(2) << "\n";
  } else {
    std::ofstream o(out);
    if (!o) throw InputError(out, "cannot write");
    o << j.dump(2) << "\n";
  }
  if (!png.empty()) {
    layout::PictureOptions po;
    po.pixels_per_cell = grid.cols < 500 ? 2 : 1;
    if (!cv::imwrite(png, layout::draw_layout(map, parsed.elements, r, po))) throw InputError(png, "cannot write the picture");
  }
  std::fprintf(stderr, "layout: %s, %zu elements, %.2f ms, total cost %.3f%s%s\n", layout::to_string(r.status), r.elements.size(), r.time_ms,
               r.total_cost, r.message.empty() ? "" : ": ", r.message.c_str());
  return 0;
}

}  // namespace

FLOWPUT_COMMAND(layout, "layout", "layout --scene DIR --frame N --elements FILE.json [--out F] [--png F]",
                "place UI elements on a frame's projectability map", 62, run_layout);

}  // namespace flowput::cli
