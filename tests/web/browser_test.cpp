// The web pages in a real browser: Debian's headless Chromium driven over the DevTools protocol
// (cdp.hpp) against a server on the simulated table. The inspector must draw the tracked object
// where the simulator put it and a simulated touch where it was made; the web photo browser
// must show a landmark's photo after a touch on it. Screenshots go to the build tree
// (build/tests/web/*.png) and are checked for what they claim. Without chromium: skipped.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include "cdp.hpp"
#include "io/bop_scene.hpp"
#include "io/mesh_io.hpp"
#include "sim/shapes.hpp"
#include "touch/touch_regions.hpp"
#include "sim/simulator.hpp"
#include "web_fixture.hpp"

using namespace flowput;
using namespace flowput::test;

namespace {

std::unique_ptr<Chromium>& browser() {
  static std::unique_ptr<Chromium> b;
  return b;
}

class Browser : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (const auto bin = find_chromium()) browser() = std::make_unique<Chromium>(*bin);
  }
  static void TearDownTestSuite() { browser().reset(); }
  void SetUp() override {
    if (!browser()) GTEST_SKIP() << "chromium is not installed (apt-get install chromium): the browser tests are skipped";
  }
};

cv::Mat save_and_decode(const std::string& png, const std::string& name) {
  const std::string path = std::string(FLOWPUT_TEST_OUT_DIR) + "/" + name;
  std::ofstream(path, std::ios::binary) << png;
  return cv::imdecode(std::vector<std::uint8_t>(png.begin(), png.end()), cv::IMREAD_COLOR);  // BGR
}

// Pixels within `radius` of (x, y) whose colour is within 60 of `bgr` on every channel.
int count_near(const cv::Mat& img, double x, double y, int radius, cv::Vec3b bgr) {
  int n = 0;
  for (int v = static_cast<int>(y) - radius; v <= static_cast<int>(y) + radius; ++v)
    for (int u = static_cast<int>(x) - radius; u <= static_cast<int>(x) + radius; ++u) {
      if (u < 0 || v < 0 || u >= img.cols || v >= img.rows || std::hypot(u - x, v - y) > radius) continue;
      const cv::Vec3b p = img.at<cv::Vec3b>(v, u);
      if (std::abs(p[0] - bgr[0]) < 60 && std::abs(p[1] - bgr[1]) < 60 && std::abs(p[2] - bgr[2]) < 60) ++n;
    }
  return n;
}

// The depth canvas's place on the page and its pixel size.
struct CanvasRect {
  double left, top, width, height, pixels_w, pixels_h;
  double page_x(double u) const { return left + u * width / pixels_w; }
  double page_y(double v) const { return top + v * height / pixels_h; }
};
CanvasRect canvas_rect(CdpPage& page, const std::string& id) {
  const json r = page.eval("(() => { const c = document.getElementById('" + id +
                           "'); const r = c.getBoundingClientRect(); return [r.left, r.top, r.width, r.height, c.width, c.height]; })()");
  return {r[0], r[1], r[2], r[3], r[4], r[5]};
}

// A table point → the depth image's pixel, by the simulator's own camera (the truth).
Eigen::Vector2d truth_pixel(const sensor::SimSource& sim, const Eigen::Vector3d& p_table) {
  const Pose T_camera_table = sim.simulator().T_table_camera().inverse();
  return *sim.simulator().depth_camera().project((T_camera_table.cast<double>() * p_table));
}

// The standard deviation of the grey values in a canvas's rectangle of the screenshot: a blank
// (one-colour) canvas has ~0.
double grey_stddev(const cv::Mat& img, const CanvasRect& r) {
  cv::Mat grey;
  cv::cvtColor(img(cv::Rect(static_cast<int>(r.left), static_cast<int>(r.top), static_cast<int>(r.width), static_cast<int>(r.height))), grey, cv::COLOR_BGR2GRAY);
  cv::Scalar mean, sd;
  cv::meanStdDev(grey, mean, sd);
  return sd[0];
}

sim::HandPose press_pose(double x, double y) {
  const double sx = x + 0.05, sy = -0.85, down = 50 * M_PI / 180;
  const double hx = x - sx, hy = y - sy, n = std::hypot(hx, hy);
  sim::HandPose p;
  p.fingertip = Eigen::Vector3f(static_cast<float>(x), static_cast<float>(y), 0.008f);
  p.finger_dir = Eigen::Vector3f(static_cast<float>(hx / n * std::cos(down)), static_cast<float>(hy / n * std::cos(down)), static_cast<float>(-std::sin(down)));
  p.shoulder = Eigen::Vector3f(static_cast<float>(sx), static_cast<float>(sy), 0.30f);
  return p;
}

std::string error_code_of(const json& reply) { return reply.contains("error") ? reply["error"].value("code", "") : std::string("(no error)"); }

std::string url(const WebServed& s, const std::string& path) { return "http://127.0.0.1:" + std::to_string(s.port()) + path; }

}  // namespace

TEST_F(Browser, InspectorShowsTheTrackedObjectWhereTheSimulatorPutIt) {
  int run = 0;
  for (const auto& [x, y, yaw] : {std::tuple{0.12, -0.08, 40.0}, std::tuple{-0.25, 0.15, -60.0}}) {
    WebServed served({}, "", x, y, yaw);
    ASSERT_TRUE(served.register_and_track("car", toy_car_ply_path())) << "the car was not tracked";
    auto page = browser()->new_page();
    page->navigate(url(served, "/inspector.html"));
    ASSERT_TRUE(page->wait_for("window.inspector && inspector.drawn.objects.length > 0", 10)) << "no object drawn";
    // How soon after the navigation's start (performance.now()) the object was drawn: a speed,
    // so bench/web/web_bench holds it to the 2 s; here it is only recorded.
    RecordProperty("first_object_ms", std::to_string(page->eval("inspector.firstObjectMs").get<double>()));
    const json marker = page->eval("inspector.drawn.objects[0]");
    const sim::SceneState st = served.sim->simulator().state_at(served.sim->last_frame_truth().timestamp_s, served.sim->overrides());
    const Eigen::Vector3d truth = st.T_table_object[0].translation().cast<double>();
    EXPECT_NEAR(truth.x(), x, 1e-6);
    const Eigen::Vector2d px = truth_pixel(*served.sim, truth);
    // Tracking holds 3 mm (docs/PERCEPTION.md): ~1 px at 95 cm with a Kinect v2's fx 365; 4 px for the first frames' fit.
    EXPECT_NEAR(marker["u"].get<double>(), px.x(), 4.0);
    EXPECT_NEAR(marker["v"].get<double>(), px.y(), 4.0);

    page->wait_for("inspector.draws > 10", 5);
    const cv::Mat shot = save_and_decode(page->screenshot_png(), "inspector_object_" + std::to_string(run++) + ".png");
    const CanvasRect r = canvas_rect(*page, "depth");
    EXPECT_GT(grey_stddev(shot, r), 10) << "the depth canvas is blank";
    // The magenta marker (radius 7 px: ~150 pixels) drawn at the simulator's place.
    EXPECT_GT(count_near(shot, r.page_x(px.x()), r.page_y(px.y()), 8, cv::Vec3b(255, 0, 255)), 40);
    // ... and not at a place the car is not (the mirrored point across the table's centre).
    const Eigen::Vector2d elsewhere = truth_pixel(*served.sim, Eigen::Vector3d(-x, -y, 0));
    EXPECT_LT(count_near(shot, r.page_x(elsewhere.x()), r.page_y(elsewhere.y()), 8, cv::Vec3b(255, 0, 255)), 5);
  }
}

TEST_F(Browser, ASimulatedTouchAppearsOnThePage) {
  WebServed served({}, "", -0.1, 0.1, 20);
  auto page = browser()->new_page();
  page->navigate(url(served, "/inspector.html"));
  ASSERT_TRUE(page->wait_for("window.inspector && inspector.depthHeader", 15)) << "no depth frame on the page";
  const double tx = 0.28, ty = -0.12;
  served.sim->set_hand_pose(served.sim->hand_index("right"), press_pose(tx, ty));
  ASSERT_TRUE(page->wait_for("[...inspector.touches.values()].some((k) => !k.up_at)", 20)) << "no touch on the page";
  const json t = page->eval("[...inspector.touches.values()].find((k) => !k.up_at).touch.point_table");
  // The contact's centre and its smoothing: within 2 cm of the pressed point (docs/TOUCH.md).
  EXPECT_NEAR(t["x"].get<double>(), tx, 0.02);
  EXPECT_NEAR(t["y"].get<double>(), ty, 0.02);
  page->wait_for("inspector.draws > 10", 5);
  const cv::Mat shot = save_and_decode(page->screenshot_png(), "inspector_touch.png");
  const CanvasRect r = canvas_rect(*page, "depth");
  const Eigen::Vector2d px = truth_pixel(*served.sim, Eigen::Vector3d(tx, ty, 0));
  // The cyan touch dot (radius 5 px) within 2 cm (~8 px) of the pressed point's pixel.
  EXPECT_GT(count_near(shot, r.page_x(px.x()), r.page_y(px.y()), 12, cv::Vec3b(255, 255, 0)), 15);
  served.sim->set_hand_pose(served.sim->hand_index("right"), std::nullopt);
  EXPECT_TRUE(page->wait_for("[...inspector.touches.values()].every((k) => k.up_at)", 20)) << "the touch did not come up";
}

TEST_F(Browser, WebPhotoBrowserShowsAPhotoAfterATouchOnALandmark) {
  const std::string yaml =
      "name: web_photo_browser\nframes: 100000\ntable: {size: [1.6, 1.0], base: wood}\n"
      "objects:\n  - {name: relief, model: relief_map, pose: [0.02, -0.03, 10]}\n"
      "hands:\n  - name: right\n    side: south\n    offset: 0.07\n    touches:\n"
      "      - {target: relief, top: [-0.035, 0.012], start: 2.0, dwell: 0.6}\n";
  WebServed served(sim::parse_scenario(yaml, "web_photo_browser.yaml", std::filesystem::temp_directory_path()), {}, "");
  std::ifstream in(std::string(FLOWPUT_SOURCE_DIR) + "/scenarios/regions/relief_map.regions.json");
  const std::string regions((std::istreambuf_iterator<char>(in)), {});
  ASSERT_TRUE(served.register_and_track("relief", shape_ply_path("relief_map"), regions)) << "the relief was not tracked";
  auto page = browser()->new_page(1000, 700);
  page->navigate(url(served, "/apps/photo_browser.html"));
  ASSERT_TRUE(page->wait_for("window.app && app.ready && app.objectId > 0", 15)) << page->eval("document.body.innerText").dump();
  served.rt->restart_source();  // the scenario again from 0 s: its scripted touch on the main peak at 2 s
  ASSERT_TRUE(page->wait_for("app.shown.peak && app.shown.peak.placement", 40)) << page->eval("app.lines.join('\\n')").dump();
  // The server laid the photo out (what the projector shows), visible.
  bool visible = false;
  for (int i = 0; i < 100 && !visible; ++i) {
    for (const server::Placement& p : served.rt->scene().layout().placements)
      if (p.id == "photo-peak") visible = p.visible;
    if (!visible) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(visible) << "photo-peak is not visible in the server's layout";
  const cv::Mat shot = save_and_decode(page->screenshot_png(), "photo_browser.png");
  const json r = page->eval("(() => { const r = document.querySelector('#photos canvas').getBoundingClientRect(); return [r.left, r.top, r.width, r.height]; })()");
  // The photo on the page: the main peak's sky, rgb(120, 170, 230), over much of its upper half.
  int sky = 0;
  for (int v = static_cast<int>(r[1].get<double>()) + 6; v < static_cast<int>(r[1].get<double>() + r[3].get<double>() * 0.3); ++v)
    for (int u = static_cast<int>(r[0].get<double>()) + 6; u < static_cast<int>(r[0].get<double>() + r[2].get<double>()) - 6; ++u) {
      const cv::Vec3b p = shot.at<cv::Vec3b>(v, u);
      sky += std::abs(p[0] - 230) < 10 && std::abs(p[1] - 170) < 10 && std::abs(p[2] - 120) < 10;
    }
  EXPECT_GT(sky, 1000) << "the photo is not on the page";
}

// The real command: `flowput serve --source sim:toy_car --model car=... --http 127.0.0.1:0` as its
// own process; the inspector it serves shows the source in its status and draws the standing
// car at the simulator's place (sim:toy_car's `car` at the table's centre).
TEST_F(Browser, FlowputServeHttpServesTheInspector) {
  const std::string port_file = std::string(FLOWPUT_TEST_OUT_DIR) + "/serve_http_port";
  std::filesystem::remove(port_file);
  const std::string model = "car=" + toy_car_ply_path();
  const pid_t pid = fork();
  if (pid == 0) {
    const int devnull = open("/dev/null", O_WRONLY);
    dup2(devnull, 1);
    execl(FLOWPUT_BINARY, FLOWPUT_BINARY, "serve", "--source", "sim:toy_car", "--model", model.c_str(), "--listen", "127.0.0.1:0", "--http", "127.0.0.1:0",
          "--http-port-file", port_file.c_str(), "--quiet", static_cast<char*>(nullptr));
    _exit(127);
  }
  ASSERT_GT(pid, 0);
  int port = 0;
  for (int i = 0; i < 600 && !port; ++i) {
    std::ifstream in(port_file);
    if (!(in >> port)) port = 0;
    if (!port) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_GT(port, 0) << "flowput serve --http wrote no port";
  auto page = browser()->new_page();
  page->navigate("http://127.0.0.1:" + std::to_string(port) + "/inspector.html");
  EXPECT_TRUE(page->wait_for("window.inspector && inspector.status && inspector.status.source.description === 'sim:toy_car'", 30));
  // The standing car at (0, 0): its marker within 4 px of the table's centre as the depth header's camera sees it (tracking: 3 mm).
  EXPECT_TRUE(page->wait_for(
      "inspector.drawn.objects.some((m) => { const o = inspector.objects.get(m.object_id); const t = o.T_table_object.translation;"
      " return Math.hypot(t.x, t.y) < 0.01; })",
      60))
      << "the standing car is not drawn";
  const json centre = page->eval("(() => { const h = inspector.depthHeader, T = h.T_camera_table, c = h.camera;"
                                 " return [c.fx * T[3] / T[11] + c.cx, c.fy * T[7] / T[11] + c.cy]; })()");
  const json m = page->eval("inspector.drawn.objects.find((m) => Math.hypot(inspector.objects.get(m.object_id).T_table_object.translation.x,"
                            " inspector.objects.get(m.object_id).T_table_object.translation.y) < 0.01)");
  // The table's centre (0, 0, 0) through the pinhole alone; distortion moves the centre of the image by < 1 px.
  EXPECT_NEAR(m["u"].get<double>(), centre[0].get<double>(), 4.0);
  EXPECT_NEAR(m["v"].get<double>(), centre[1].get<double>(), 4.0);
  const cv::Mat shot = save_and_decode(page->screenshot_png(), "serve_http_inspector.png");
  EXPECT_GT(grey_stddev(shot, canvas_rect(*page, "depth")), 10) << "the depth canvas is blank";
  kill(pid, SIGINT);
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "flowput serve did not end cleanly on SIGINT";
}

// A mesh file dropped on the inspector is registered through the socket (Models/RegisterModel),
// and the car is then recognised as that model; a file that is not a mesh, and a broken mesh,
// are refused on the page with the reason.
TEST_F(Browser, AMeshFileDroppedOnTheInspectorIsRegistered) {
  WebServed served({}, "", 0.15, 0.1, -30);
  auto page = browser()->new_page();
  page->navigate(url(served, "/inspector.html"));
  ASSERT_TRUE(page->wait_for("window.inspector && inspector.ready", 15));
  std::ifstream in(toy_car_ply_path(), std::ios::binary);
  const std::string ply((std::istreambuf_iterator<char>(in)), {});
  auto drop = [&](const std::string& name, const std::string& bytes) {
    page->eval("(() => { const b = Uint8Array.from(atob('" + base64(bytes) + "'), (c) => c.charCodeAt(0));"
               " const dt = new DataTransfer(); dt.items.add(new File([b], '" + name + "'));"
               " document.dispatchEvent(new DragEvent('drop', {dataTransfer: dt, bubbles: true, cancelable: true})); return true; })()");
  };
  page->eval("document.getElementById('unit').value = 'm'");
  drop("notes.txt", "hello");
  drop("broken.ply", "ply\nformat ascii 1.0\nelement vertex 3\n");
  drop("dropped_car.ply", ply);
  ASSERT_TRUE(page->wait_for("document.getElementById('log').textContent.includes(\"registered model 1 'dropped_car'\")", 30))
      << page->eval("document.getElementById('log').textContent").dump();
  const std::string text = page->eval("document.getElementById('log').textContent").get<std::string>();
  EXPECT_NE(text.find("notes.txt: not a PLY, STL or OBJ file"), std::string::npos) << text;
  EXPECT_NE(text.find("broken.ply: INVALID_ARGUMENT"), std::string::npos) << text;
  bool tracked = false;
  for (int i = 0; i < 600 && !tracked; ++i) {
    for (const server::ObjectInfo& o : served.rt->tracked_objects())
      tracked |= o.model_name == "dropped_car" && std::hypot(o.T_table_object.translation().x() - 0.15f, o.T_table_object.translation().y() - 0.1f) < 0.01f;
    if (!tracked) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(tracked) << "the car was not recognised as the dropped model at its place";
}

namespace {

// Distance from p to the closed polygon's boundary, and whether p is inside it (even-odd).
double polygon_distance(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& p, bool* inside) {
  double best = 1e9;
  bool in = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Eigen::Vector2d a = poly[j], b = poly[i], d = b - a;
    const double t = std::clamp((p - a).dot(d) / std::max(1e-18, d.squaredNorm()), 0.0, 1.0);
    best = std::min(best, (a + t * d - p).norm());
    if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < a.x() + (p.y() - a.y()) / (b.y() - a.y()) * (b.x() - a.x())) in = !in;
  }
  if (inside) *inside = in;
  return best;
}

std::vector<Eigen::Vector2d> table_points(const json& a) {
  std::vector<Eigen::Vector2d> out;
  for (const json& p : a) out.emplace_back(p["x"].get<double>(), p["y"].get<double>());
  return out;
}
std::vector<Eigen::Vector2d> pixel_points(const json& a) {
  std::vector<Eigen::Vector2d> out;
  for (const json& p : a) out.emplace_back(p["u"].get<double>(), p["v"].get<double>());
  return out;
}

// Pixels of the colour along the polygon's edges (at each edge's midpoint, within 3 px), page
// coordinates through the canvas's rectangle: how many edges show it.
int edges_drawn(const cv::Mat& shot, const CanvasRect& r, const std::vector<Eigen::Vector2d>& px, cv::Vec3b bgr) {
  int n = 0;
  for (size_t i = 0; i < px.size(); ++i) {
    const Eigen::Vector2d m = 0.5 * (px[i] + px[(i + 1) % px.size()]);
    if (m.x() < 3 || m.y() < 3 || m.x() > r.pixels_w - 3 || m.y() > r.pixels_h - 3) continue;
    n += count_near(shot, r.page_x(m.x()), r.page_y(m.y()), 3, bgr) > 0;
  }
  return n;
}

}  // namespace

// The table view's outlines: the car's footprint from its model at its pose (against the mesh's
// vertices at the simulator's pose), an element's rectangle at its size and scale (against the
// server's placement), the projector's frame (each point back through the simulator's projector
// lands on its image border), the car's maximum-space contour (around the car), each drawn in its
// colour in the screenshot; and the table model's health in the status as the server reports it.
TEST_F(Browser, InspectorDrawsOutlinesTheProjectorFrameTheMaxSpaceAndTheTableModel) {
  int run = 0;
  for (const auto& [x, y, yaw] : {std::tuple{0.1, -0.05, 30.0}, std::tuple{-0.2, 0.12, -75.0}}) {
    WebServed served({}, "", x, y, yaw);
    ASSERT_TRUE(served.register_and_track("car", toy_car_ply_path())) << "the car was not tracked";
    JsonSocket s(served.port());
    cv::Mat3b img(60, 100, cv::Vec3b(40, 40, 40));
    std::vector<std::uint8_t> png;
    cv::imencode(".png", img, png);
    const std::string png64 = base64(std::string(png.begin(), png.end()));
    const double ax = x > 0 ? -0.35 : 0.35, ay = 0.2;
    const json put = s.call("Elements/PutElement", {{"element", {{"element_id", "card"},
                                                                 {"content", {{"encoding", "PNG"}, {"data", png64}}},
                                                                 {"size", {{"x", 0.10}, {"y", 0.06}}},
                                                                 {"anchor", {{"table_point", {{"x", ax}, {"y", ay}, {"z", 0}}}}}}}});
    ASSERT_TRUE(put.contains("response")) << put.dump();
    const int car_id = served.rt->tracked_objects().at(0).object_id;
    const json layer = s.call("ObjectContent/SetContextLayer", {{"object_id", car_id},
                                                               {"image", {{"encoding", "PNG"}, {"data", png64}}},
                                                               {"metres_per_pixel", 0.003}});
    ASSERT_TRUE(layer.contains("response")) << layer.dump();

    auto page = browser()->new_page();
    page->navigate(url(served, "/inspector.html"));
    ASSERT_TRUE(page->wait_for("window.inspector && inspector.drawn.footprints.length > 0 && inspector.drawn.elements.length > 0"
                               " && inspector.drawn.projector && inspector.drawn.maxSpace.length > 0 && inspector.status",
                               30))
        << page->eval("window.inspector ? JSON.stringify({d: inspector.drawn, t: inspector.table}) : 'no inspector'").dump();
    page->wait_for("inspector.draws > 10", 5);
    // Paused: the page neither draws nor takes events, so what it drew last, its state and the
    // screenshot are the same moment.
    page->eval("document.getElementById('pause').click(); true");
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    const json drawn = page->eval("inspector.drawn");
    const json shown = page->eval("inspector.elements.get('card')");
    const cv::Mat shot = save_and_decode(page->screenshot_png(), "inspector_outlines_" + std::to_string(run++) + ".png");
    const json layout = s.call("Elements/GetLayout", json::object())["response"];
    const CanvasRect r = canvas_rect(*page, "table");

    // The footprint: the toy car's vertices at the simulator's pose all inside it (or within
    // 5 mm: tracking's 3 mm and 1° at the car's 7 cm radius), each of its corners within 5 mm of
    // a vertex.
    const sim::SceneState st = served.sim->simulator().state_at(served.sim->last_frame_truth().timestamp_s, served.sim->overrides());
    const Pose T_truth = st.T_table_object[0];
    const TriangleMesh mesh = load_mesh(toy_car_ply_path());
    const json& foot = drawn["footprints"][0];
    const std::vector<Eigen::Vector2d> fp = table_points(foot["table"]);
    ASSERT_GE(fp.size(), 4u);
    double worst_out = 0;
    for (size_t i = 0; i < mesh.vertices.size(); i += 7) {
      const Eigen::Vector3f v = T_truth * mesh.vertices[i];
      bool inside = false;
      const double d = polygon_distance(fp, v.head<2>().cast<double>(), &inside);
      if (!inside) worst_out = std::max(worst_out, d);
    }
    EXPECT_LT(worst_out, 0.005) << "a vertex of the car lies outside the drawn footprint";
    for (const Eigen::Vector2d& c : fp) {
      double nearest = 1;
      for (const Eigen::Vector3f& v : mesh.vertices) nearest = std::min(nearest, ((T_truth * v).head<2>().cast<double>() - c).norm());
      EXPECT_LT(nearest, 0.005) << "a corner of the drawn footprint is not at the car";
    }
    EXPECT_GE(edges_drawn(shot, r, pixel_points(foot["px"]), cv::Vec3b(255, 0, 255)), static_cast<int>(fp.size()) * 3 / 4);

    // The element's rectangle: the size put (GetLayout's size), at the scale, angle and centre
    // of the page's last layout event for it.
    const json& pl = layout["placements"][0];
    ASSERT_EQ(pl["element_id"], "card");
    EXPECT_NEAR(pl["size"]["x"].get<double>(), 0.10, 1e-6);  // float metres
    EXPECT_NEAR(pl["size"]["y"].get<double>(), 0.06, 1e-6);
    const json& el = drawn["elements"][0];
    const std::vector<Eigen::Vector2d> rc = table_points(el["table"]);
    ASSERT_EQ(rc.size(), 4u);
    const double scale = shown["scale"].get<double>(), angle = shown["angle"].get<double>();
    EXPECT_NEAR((rc[1] - rc[0]).norm(), 0.10 * scale, 1e-5);  // float placements: ~1e-7 m
    EXPECT_NEAR((rc[2] - rc[1]).norm(), 0.06 * scale, 1e-5);
    EXPECT_NEAR((rc[1] - rc[0]).dot(rc[2] - rc[1]), 0.0, 1e-9);  // square corners
    EXPECT_NEAR(std::remainder(std::atan2(rc[1].y() - rc[0].y(), rc[1].x() - rc[0].x()) - angle, 2 * M_PI), 0.0, 1e-4);
    const Eigen::Vector2d centre = 0.25 * (rc[0] + rc[1] + rc[2] + rc[3]);
    EXPECT_NEAR(centre.x(), shown["centre_table"]["x"].get<double>(), 1e-6);
    EXPECT_NEAR(centre.y(), shown["centre_table"]["y"].get<double>(), 1e-6);
    // The page's place is from a layout update the server had made by then.
    EXPECT_LE(std::stoull(shown["layout_update"].get<std::string>()), std::stoull(pl["layout_update"].get<std::string>()));
    EXPECT_EQ(edges_drawn(shot, r, pixel_points(el["px"]), cv::Vec3b(31, 154, 255)), 4);

    // The projector's frame: every point through the simulator's projector on its image border.
    const json& pj = drawn["projector"];
    const std::vector<Eigen::Vector2d> pf = table_points(pj["table"]);
    EXPECT_EQ(pf.size(), 32u);
    const CameraModel& pc = served.sim->simulator().projector_camera();
    const Pose T_projector_table = served.sim->simulator().T_table_projector().inverse();
    for (const Eigen::Vector2d& p : pf) {
      const auto uv = pc.project((T_projector_table * Eigen::Vector3f(static_cast<float>(p.x()), static_cast<float>(p.y()), 0)).cast<double>());
      ASSERT_TRUE(uv.has_value());
      const double border = std::min({std::abs(uv->x() + 0.5), std::abs(uv->x() - (pc.width - 0.5)), std::abs(uv->y() + 0.5), std::abs(uv->y() - (pc.height - 0.5))});
      EXPECT_LT(border, 0.05);  // float table points (≈ 1e-7 m at ~1 m): far below 0.05 px
    }
    EXPECT_GE(edges_drawn(shot, r, pixel_points(pj["px"]), cv::Vec3b(0, 252, 124)), 8) << "the projector's frame is not drawn";

    // The maximum-space contour: the server's, around the car.
    const json table = s.call("Surface/GetTable", json::object())["response"];
    const json& ms = drawn["maxSpace"][0];
    EXPECT_EQ(ms["object_id"].get<int>(), car_id);
    const std::vector<Eigen::Vector2d> contour = table_points(ms["table"]);
    bool car_inside = false;
    polygon_distance(contour, T_truth.translation().head<2>().cast<double>(), &car_inside);
    EXPECT_TRUE(car_inside) << "the car is not inside its maximum-space contour";
    EXPECT_GE(edges_drawn(shot, r, pixel_points(ms["px"]), cv::Vec3b(255, 136, 179)), static_cast<int>(contour.size()) / 2);

    // The table model: learned on the simulated table, the status row shows the page's numbers.
    const json& h = table["table_model"];
    EXPECT_EQ(h["state"], "ready");
    EXPECT_TRUE(h["ok"].get<bool>());
    EXPECT_GT(h["learned_share"].get<double>(), 0.5);
    EXPECT_LE(h["learned_share"].get<double>(), 1.0);
    EXPECT_GE(h["modelled_share"].get<double>(), h["learned_share"].get<double>());
    EXPECT_GE(std::stoll(h["plane_refit_frame"].get<std::string>()), 0);
    const json seen = page->eval("[inspector.statusTable.table_model.learned_share, document.getElementById('status').textContent]");
    EXPECT_NEAR(seen[0].get<double>(), h["learned_share"].get<double>(), 0.02);
    char pct[32];
    std::snprintf(pct, sizeof pct, "%.1f%% learned", 100 * seen[0].get<double>());
    EXPECT_NE(seen[1].get<std::string>().find(std::string("ready: ") + pct), std::string::npos) << seen[1];

    // The IR view: the source's IR frames drawn (the simulated camera gives IR): not blank.
    ASSERT_TRUE(page->wait_for("inspector.irHeader != null", 10)) << "no IR frame on the page";
    const double ir_sd = page->eval(
        "(() => { const c = document.getElementById('ir'), d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;"
        " let s = 0, s2 = 0, n = 0; for (let i = 0; i < d.length; i += 4) s += d[i], s2 += d[i] * d[i], n += 1;"
        " return Math.sqrt(s2 / n - (s / n) ** 2); })()").get<double>();
    EXPECT_GT(ir_sd, 5) << "the IR canvas is blank";
  }
}

// The inspector's Record button: a clip named on the page is recorded on the server (the
// socket's `record`) while it runs; Stop completes it; the folder reads back as a BOP recording
// with as many frames as the page reports.
TEST_F(Browser, TheInspectorsRecordButtonRecordsAClipThatReadsBack) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("flowput_web_record_page_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  web::WebServerConfig w;
  w.record_dir = dir;
  WebServed served(w, "", 0.05, 0.1, 10);
  auto page = browser()->new_page();
  page->navigate(url(served, "/inspector.html"));
  ASSERT_TRUE(page->wait_for("window.inspector && inspector.ready && inspector.recording", 15));
  EXPECT_EQ(page->eval("document.getElementById('record').textContent"), "Record");
  page->eval("document.getElementById('clip').value = 'page_clip'; document.getElementById('record').click(); true");
  ASSERT_TRUE(page->wait_for("inspector.recording.recording && inspector.recording.frames_written >= 5", 30))
      << page->eval("document.getElementById('log').textContent").dump();
  EXPECT_EQ(page->eval("document.getElementById('record').textContent"), "Stop");
  page->eval("document.getElementById('record').click(); true");
  ASSERT_TRUE(page->wait_for("!inspector.recording.recording && inspector.recording.frames_written > 0", 30));
  const json r = page->eval("inspector.recording");
  EXPECT_EQ(r["directory"], (dir / "page_clip").string());
  EXPECT_EQ(r["error"], "");
  const BopScene scene = BopScene::open(dir / "page_clip");
  EXPECT_EQ(static_cast<std::int64_t>(scene.num_frames()), r["frames_written"].get<std::int64_t>());
  EXPECT_NE(page->eval("document.getElementById('recording').textContent").get<std::string>().find((dir / "page_clip").string()), std::string::npos);
  std::filesystem::remove_all(dir);
}

// The region editor (/regions.html): a box's top-face triangles on its -x half painted in one
// stroke of real mouse input (CDP Input events through each triangle's centre as the page
// projects it), named and saved; the saved file, read by the touch module's parser and checked
// against the mesh, names exactly those triangles.
TEST_F(Browser, TheRegionEditorSavesAndAppliesThePaintedTriangles) {
  WebServed served;
  const TriangleMesh box = sim::box(0.10f, 0.06f, 0.04f);
  const std::string ply = (std::filesystem::temp_directory_path() / ("flowput_web_box_" + std::to_string(getpid()) + ".ply")).string();
  save_ply(ply, box);
  JsonSocket s(served.port());
  const json reg = s.call("Models/RegisterModel", {{"name", "box"}, {"mesh_path", ply}, {"unit", "METRE"}});
  ASSERT_TRUE(reg.contains("response")) << reg.dump();
  bool taken = false;  // the frame thread takes the model up at its next frame
  for (int i = 0; i < 100 && !taken; ++i) {
    taken = s.call("Models/GetModelMesh", {{"name", "box"}}).contains("response");
    if (!taken) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(taken);
  EXPECT_EQ(error_code_of(s.call("Models/GetModelMesh", {{"name", "nothing"}})), "NOT_FOUND");

  std::vector<int> expected;  // top face (normal up), centre at x < 0
  for (size_t t = 0; t < box.triangles.size(); ++t) {
    const Eigen::Vector3f n = box.face_normal_scaled(t).normalized();
    const Eigen::Vector3f c = (box.vertex(t, 0) + box.vertex(t, 1) + box.vertex(t, 2)) / 3;
    if (n.z() > 0.9f && c.x() < -0.005f) expected.push_back(static_cast<int>(t));
  }
  ASSERT_GE(expected.size(), 4u);

  auto page = browser()->new_page();
  page->navigate(url(served, "/regions.html?model=box"));
  ASSERT_TRUE(page->wait_for("window.editor && editor.ready && editor.model && editor.screen", 15)) << page->eval("document.body.innerText").dump();
  EXPECT_EQ(page->eval("editor.model.triangles.length / 3").get<size_t>(), box.triangles.size());
  page->eval("document.getElementById('brush').value = 0; true");
  const CanvasRect r = canvas_rect(*page, "view");
  for (size_t i = 0; i < expected.size(); ++i) {
    const json c = page->eval("(() => { const s = editor.screen[" + std::to_string(expected[i]) +
                              "].p; return [(s[0] + s[2] + s[4]) / 3, (s[1] + s[3] + s[5]) / 3]; })()");
    const json at = {{"x", r.page_x(c[0].get<double>())}, {"y", r.page_y(c[1].get<double>())}, {"button", "left"}, {"buttons", 1}};
    json ev = at;
    ev["type"] = i == 0 ? "mousePressed" : "mouseMoved";
    if (i == 0) ev["clickCount"] = 1;
    page->send("Input.dispatchMouseEvent", ev);
    if (i + 1 == expected.size()) {
      json up = at;
      up["type"] = "mouseReleased";
      up["clickCount"] = 1;
      page->send("Input.dispatchMouseEvent", up);
    }
  }
  EXPECT_EQ(page->eval("editor.painting.size").get<size_t>(), expected.size());
  page->eval("document.getElementById('name').value = 'left_top'; document.getElementById('add').click();"
             " document.getElementById('save').click(); true");
  ASSERT_TRUE(page->wait_for("editor.saved", 5)) << page->eval("document.getElementById('msg').textContent").dump();
  save_and_decode(page->screenshot_png(), "region_editor.png");
  const std::string text = page->eval("editor.saved").get<std::string>();
  const touch::RegionSet set = touch::parse_regions(text, "the editor's region file");
  EXPECT_EQ(set.model, "box");
  ASSERT_EQ(set.regions.size(), 1u);
  EXPECT_EQ(set.regions[0].name, "left_top");
  std::vector<int> got = set.regions[0].triangles;
  std::sort(got.begin(), got.end());
  EXPECT_EQ(got, expected);
  EXPECT_NO_THROW(touch::check_regions(set, box.triangles.size(), 1000000, "the editor's region file"));

  // Apply: the running model's regions are the painted ones (Models/SetModelRegions), as the
  // server lists them to any client.
  page->eval("document.getElementById('apply').click(); true");
  ASSERT_TRUE(page->wait_for("editor.applied", 5)) << page->eval("document.getElementById('msg').textContent").dump();
  EXPECT_FALSE(page->eval("editor.applied").contains("error")) << page->eval("editor.applied").dump();
  const json listed = s.call("Models/ListModels", json::object());
  ASSERT_TRUE(listed.contains("response")) << listed.dump();
  const json& regions = listed["response"]["models"][0]["regions"];
  ASSERT_EQ(regions.size(), 1u) << listed.dump();
  EXPECT_EQ(regions[0]["name"], "left_top");
  std::vector<int> served_triangles = regions[0]["triangles"].get<std::vector<int>>();
  std::sort(served_triangles.begin(), served_triangles.end());
  EXPECT_EQ(served_triangles, expected);
  std::filesystem::remove(ply);
}
