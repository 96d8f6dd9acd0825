// flowput projectability: the table map and the projectability map (§5.1) of one frame of a
// recorded scene, as a picture of P and its four parts.
#include <algorithm>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "cli/commands.hpp"
#include "core/depth_cloud.hpp"
#include "core/error.hpp"
#include "io/bop_scene.hpp"
#include "perception/table_plane.hpp"
#include "surface/map_image.hpp"
#include "surface/projectability.hpp"
#include "surface/table_map.hpp"

namespace flowput::cli {
namespace {

const char* kUsage =
    "usage: flowput projectability --scene DIR --frame N --png map.png [--area X0,Y0,X1,Y1] [--cell M]\n"
    "Builds the table map of frame N (its index in the scene, from 0) of the BOP scene in DIR and its\n"
    "projectability map P = C + L + D + U (§5.1, default weights 1), and writes a picture: the\n"
    "top-down colour, P and its four parts as heat maps (blue good, red bad; grey not seen).\n"
    "  --area   table-frame rectangle in metres (default -0.8,-0.5,0.8,0.5: a 1.6 x 1.0 m table)\n"
    "  --cell   cell size in metres (default 0.002)\n"
    "The table frame is the scene's (flowput_scene.json); a scene without one gets the table plane\n"
    "fitted to frame 0. Prints the share of seen cells and P's quartiles.\n";


int run_projectability(const std::vector<std::string>& args) {
  std::string dir, png;
  long long frame = -1;
  std::vector<float> area{-0.8f, -0.5f, 0.8f, 0.5f};
  float cell = 0.002f;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--scene") dir = flag_value(args, i);
    else if (a == "--frame") frame = parse_int(flag_value(args, i), "--frame", 0, 1 << 30);
    else if (a == "--png") png = flag_value(args, i);
    else if (a == "--area") area = parse_floats(flag_value(args, i), "--area", 4);
    else if (a == "--cell") cell = parse_floats(flag_value(args, i), "--cell", 1)[0];
    else if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    } else throw UsageError("unexpected argument " + a + "\n" + kUsage);
  }
  if (dir.empty() || frame < 0 || png.empty()) throw UsageError(std::string("--scene, --frame and --png are required\n") + kUsage);
  if (!(cell > 0) || !(area[2] > area[0]) || !(area[3] > area[1])) throw UsageError("--area must be X0<X1, Y0<Y1 and --cell > 0");
  const BopScene scene = BopScene::open(dir);
  if (static_cast<size_t>(frame) >= scene.num_frames())
    throw InputError(dir, "frame " + std::to_string(frame) + " does not exist (the scene has " + std::to_string(scene.num_frames()) + ")");
  const BopFrame f = scene.read_frame(static_cast<size_t>(frame));
  if (f.rgb.empty()) throw InputError(dir, "frame " + std::to_string(frame) + " has no colour image (rgb/)");
  if (scene.info().color_camera)
    throw InputError(dir, "the colour images come from a separate colour camera; the table map needs them registered to depth/");
  Pose T_camera_table = scene.info().T_camera_table;
  if (T_camera_table.isApprox(Pose::Identity())) {
    const perception::TablePlaneFit fit = perception::fit_table_plane(depth_to_points(scene.read_frame(0).depth, f.camera), {});
    if (!fit.ok) throw InputError(dir, "no table plane in the scene file and none found in frame 0: " + fit.reason);
    T_camera_table = fit.T_camera_table;
  }
  const surface::TableGrid grid = surface::TableGrid::covering(area[0], area[1], area[2], area[3], cell);
  const surface::TableMap map = surface::build_table_map(grid, f.depth, f.rgb, f.ir, f.camera, T_camera_table.inverse());
  const surface::ProjectabilityConfig cfg;
  const surface::ProjectabilityMap p = surface::compute_projectability(map, {}, cfg);
  if (!cv::imwrite(png, surface::projectability_sheet(map, p, cfg))) throw InputError(png, "cannot write the picture");
  std::vector<std::uint8_t> v;
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.cols; ++c)
      if (map.seen(r, c)) v.push_back(p.P(r, c));
  std::sort(v.begin(), v.end());
  auto q = [&](double t) { return v.empty() ? 0 : static_cast<int>(v[static_cast<size_t>(t * (v.size() - 1))]); };
  std::printf("projectability: %dx%d cells of %.1f mm, %.1f %% seen; P over seen cells: quartiles %d / %d / %d, white level %.0f; wrote %s\n",
              grid.cols, grid.rows, cell * 1e3, 100.0 * v.size() / (static_cast<double>(grid.cols) * grid.rows), q(0.25), q(0.5), q(0.75),
              p.white_level, png.c_str());
  return 0;
}

}  // namespace

FLOWPUT_COMMAND(projectability, "projectability", "projectability --scene DIR --frame N --png map.png [--area ...]",
                "the projectability map of a frame and its parts", 60, run_projectability);

}  // namespace flowput::cli
