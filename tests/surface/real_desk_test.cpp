// The projectability map of a real cluttered desk (TUM RGB-D, Kinect v1, one registered colour +
// depth frame in shared/data/tum_desk): printed matter, dark objects and depth edges score badly,
// the bare desk well. The desk plane is fitted with perception's fit_table_plane on the desk's
// pixels (the floor is the larger plane in this view).
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "core/depth_cloud.hpp"
#include "io/image_io.hpp"
#include "perception/table_plane.hpp"
#include "surface/map_image.hpp"
#include "surface/projectability.hpp"
#include "surface/table_map.hpp"

namespace flowput::surface {
namespace {

const std::filesystem::path kDir = std::filesystem::path(FLOWPUT_SHARED_DATA_DIR) / "tum_desk";

// TUM's default intrinsics of its Kinect v1 (registered depth: same as colour), 640×480.
CameraModel tum_camera() {
  CameraModel c;
  c.width = 640, c.height = 480;
  c.fx = c.fy = 525.0;
  c.cx = 319.5, c.cy = 239.5;
  return c;
}

// Image-pixel rectangles, chosen by looking at TUM_color.png (x0, y0, x1, y1):
struct Region {
  const char* what;
  int x0, y0, x1, y1;
};
// The purple magazine lying on the left desk ("Katalog"): printed matter.
constexpr Region kMagazine{"magazine", 246, 212, 300, 240};
// The dark blue cup on the right desk: a dark object (and its depth edges).
constexpr Region kCup{"dark cup", 534, 202, 551, 225};
// The yellow foam die (12 cm) on the left desk: bright and smooth, but a tall physical edge.
constexpr Region kDie{"die", 128, 198, 170, 242};
// Bare desk: between the die and the magazine, and right of the cup.
constexpr Region kBareLeft{"bare desk left", 182, 226, 230, 246};
constexpr Region kBareRight{"bare desk right", 566, 228, 614, 246};

struct DeskMap {
  TableMap map;
  ProjectabilityMap p;
  CameraModel cam;
  Pose T_camera_table;
};

DeskMap desk_map() {
  DeskMap d;
  d.cam = tum_camera();
  const DepthImage depth = read_depth_png((kDir / "TUM_depth.png").string(), 0.2);  // value / 5000 = metres: 0.2 mm a unit
  const ColorImage color = read_color((kDir / "TUM_color.png").string());
  // The desk top's pixels (rows 190–250 across the desks, which carry it in this view).
  DepthImage desk(depth.width, depth.height, 0.0f);
  for (int y = 190; y < 250; ++y)
    for (int x = 30; x < 630; ++x) desk.at(x, y) = depth.at(x, y);
  perception::TablePlaneConfig pc;
  pc.inlier_band = 0.02f;  // Kinect v1 at 2–3 m: σ ≈ 1.2 mm + 1.9 mm·(z − 0.4)² ≈ 7–12 mm
  const perception::TablePlaneFit fit = perception::fit_table_plane(depth_to_points(desk, d.cam), pc);
  EXPECT_TRUE(fit.ok) << fit.reason;
  d.T_camera_table = fit.T_camera_table;
  // The desk's extent in the table frame: its inlier pixels' bounding box.
  const Pose T_table_camera = fit.T_camera_table.inverse();
  float x0 = 1e9f, y0 = 1e9f, x1 = -1e9f, y1 = -1e9f;
  for (int y = 190; y < 250; ++y)
    for (int x = 30; x < 630; ++x) {
      const float z = depth.at(x, y);
      if (!(z > 0)) continue;
      const Eigen::Vector3f p = T_table_camera * d.cam.unproject(x, y, z).cast<float>();
      if (std::abs(p.z()) > 0.02f) continue;
      x0 = std::min(x0, p.x()), y0 = std::min(y0, p.y()), x1 = std::max(x1, p.x()), y1 = std::max(y1, p.y());
    }
  // 4 mm cells: the desk is 2–3 m away, where a pixel covers 5 mm across and ≈ 2 cm along the view.
  const TableGrid grid = TableGrid::covering(x0, y0, x1, y1, 0.004f);
  TableMapConfig mc;
  mc.ground_band = 0.025f;  // ≈ 2.5σ of the v1 at 2.5 m
  mc.fill_radius = 6;       // the pixels' 2 cm footprint along the view, in 4 mm cells
  mc.max_height = 0.6f;
  d.map = build_table_map(grid, depth, color, IrImage(), d.cam, T_table_camera, mc);
  ProjectabilityConfig cfg;
  cfg.depth_blur = 0.008f;      // the v1's noise at this distance
  cfg.depth_step_full = 0.05f;  // a 5 cm step = 255
  cfg.color_spread = 0.008f;
  d.p = compute_projectability(d.map, {}, cfg);
  return d;
}

// Mean of a part over the seen cells whose surface point projects into an image rectangle.
double mean_in(const DeskMap& d, const cv::Mat1b& part, const Region& reg, int* count = nullptr) {
  const Pose T = d.T_camera_table;
  double sum = 0;
  int n = 0;
  for (int r = 0; r < d.map.grid.rows; ++r)
    for (int c = 0; c < d.map.grid.cols; ++c) {
      if (!d.map.seen(r, c)) continue;
      const Eigen::Vector2f xy = d.map.grid.centre(c, r);
      const float h = d.map.height(r, c);
      const auto uv = d.cam.project((T * Eigen::Vector3f(xy.x(), xy.y(), h == h ? h : 0.0f)).cast<double>());
      if (!uv || uv->x() < reg.x0 || uv->x() > reg.x1 || uv->y() < reg.y0 || uv->y() > reg.y1) continue;
      sum += part(r, c), ++n;
    }
  if (count) *count = n;
  return n ? sum / n : -1;
}

TEST(RealDesk, PrintedDarkAndEdgesScoreBadlyBareDeskWell) {
  if (!std::filesystem::exists(kDir / "TUM_color.png"))
    GTEST_SKIP() << "real data not present at " << kDir << " (shared/data is absent)";
  const DeskMap d = desk_map();
  for (const Region& reg : {kMagazine, kCup, kDie, kBareLeft, kBareRight}) {
    int n = 0;
    const double P = mean_in(d, d.p.P, reg, &n);
    std::printf("%-16s %5d cells  P %5.1f  C %5.1f  L %5.1f  D %5.1f\n", reg.what, n, P, mean_in(d, d.p.smooth, reg),
                mean_in(d, d.p.light, reg), mean_in(d, d.p.depth, reg));
    EXPECT_GT(n, 20) << reg.what;
  }
  // Thresholds: the map's scale is 0 … 255; "well" is well under a quarter, "badly" above a half.
  EXPECT_LT(mean_in(d, d.p.P, kBareLeft), 60);
  EXPECT_LT(mean_in(d, d.p.P, kBareRight), 60);
  EXPECT_GT(mean_in(d, d.p.P, kMagazine), 128);
  EXPECT_GT(mean_in(d, d.p.smooth, kMagazine), 80);  // printed: colour edges
  EXPECT_GT(mean_in(d, d.p.P, kCup), 128);
  EXPECT_GT(mean_in(d, d.p.light, kCup), 80);  // dark
  EXPECT_GT(mean_in(d, d.p.P, kDie), 128);
  EXPECT_GT(mean_in(d, d.p.depth, kDie), 60);  // a physical edge
  EXPECT_LT(mean_in(d, d.p.light, kDie), 40);  // the die itself is light
  // The picture for docs/SURFACE.md (written into the build tree; docs/img has a copy).
  cv::imwrite("tum_desk_projectability.png", projectability_sheet(d.map, d.p, {}, 420));
}

}  // namespace
}  // namespace flowput::surface
