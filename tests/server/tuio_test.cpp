// TUIO 1.1 output against a real OSC receiver: a liblo server thread on a free UDP port collects
// the bundles; their alive lists, set values and fseq are checked against what was published (exact
// arithmetic) and against the simulator's ground truth (a live run).
#ifdef FLOWPUT_HAVE_TUIO
#include <gtest/gtest.h>
#include <lo/lo.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include "test_wait.hpp"
#include "core/error.hpp"
#include "io/mesh_io.hpp"
#include "sensor/sim_source.hpp"
#include "server/client.hpp"
#include "server/grpc_server.hpp"
#include "server/runtime.hpp"
#include "server/tuio_output.hpp"
#include "sim/shapes.hpp"

namespace fs = std::filesystem;
using namespace flowput;
using namespace flowput::server;
using namespace std::chrono_literals;

namespace {

// One OSC message: its path, the first (string) argument (source / alive / set / fseq), the others.
struct OscMessage {
  std::string path, command;
  std::vector<double> args;  // int32 and float arguments in order
  std::string text;          // a string argument after the command (source's name)
};
using Bundle = std::vector<OscMessage>;

class Receiver {
 public:
  Receiver() {
    thread_ = lo_server_thread_new(nullptr, nullptr);  // a free UDP port
    EXPECT_NE(thread_, nullptr);
    lo_server s = lo_server_thread_get_server(thread_);
    lo_server_add_bundle_handlers(s, &Receiver::start, &Receiver::end, this);
    lo_server_thread_add_method(thread_, nullptr, nullptr, &Receiver::message, this);
    lo_server_thread_start(thread_);
  }
  ~Receiver() {
    lo_server_thread_stop(thread_);
    lo_server_thread_free(thread_);
  }
  int port() const { return lo_server_thread_get_port(thread_); }
  std::vector<Bundle> bundles() const {
    std::lock_guard lock(mutex_);
    return bundles_;
  }

 private:
  static int start(lo_timetag, void* self) {
    auto* r = static_cast<Receiver*>(self);
    std::lock_guard lock(r->mutex_);
    r->current_.clear();
    return 0;
  }
  static int end(void* self) {
    auto* r = static_cast<Receiver*>(self);
    std::lock_guard lock(r->mutex_);
    r->bundles_.push_back(r->current_);
    return 0;
  }
  static int message(const char* path, const char* types, lo_arg** argv, int argc, lo_message, void* self) {
    auto* r = static_cast<Receiver*>(self);
    OscMessage m;
    m.path = path;
    // liblo's arguments sit in the message at 4-byte alignment, short of lo_arg's 8 (it holds
    // doubles): read them through their bytes, not through the union (UBSan: misaligned access).
    for (int i = 0; i < argc; ++i) {
      const char* arg = reinterpret_cast<const char*>(argv[i]);
      if (types[i] == 's') {
        (i == 0 ? m.command : m.text) = arg;
      } else if (types[i] == 'i') {
        std::int32_t v;
        std::memcpy(&v, arg, sizeof v);
        m.args.push_back(v);
      } else if (types[i] == 'f') {
        float v;
        std::memcpy(&v, arg, sizeof v);
        m.args.push_back(v);
      }
    }
    std::lock_guard lock(r->mutex_);
    r->current_.push_back(std::move(m));
    return 0;
  }
  lo_server_thread thread_ = nullptr;
  mutable std::mutex mutex_;
  Bundle current_;
  std::vector<Bundle> bundles_;
};

using flowput::test::eventually;

std::unique_ptr<sensor::SimSource> sim_table(const std::string& extra, bool real_time) {
  const std::string yaml = "name: tuio_test\nframes: 100000\ntable: {size: [1.6, 1.0], base: wood}\n" + extra;
  sensor::SimSourceConfig c;
  c.real_time = real_time;
  return std::make_unique<sensor::SimSource>(sim::parse_scenario(yaml, "tuio_test.yaml", fs::temp_directory_path()), c);
}

const OscMessage* find(const Bundle& b, const std::string& command) {
  for (const OscMessage& m : b)
    if (m.command == command) return &m;
  return nullptr;
}
std::vector<const OscMessage*> sets(const Bundle& b) {
  std::vector<const OscMessage*> out;
  for (const OscMessage& m : b)
    if (m.command == "set") out.push_back(&m);
  return out;
}

Event touch_event(std::int64_t frame, double t, TouchPhase phase, int id, Eigen::Vector3f p) {
  Event e;
  e.frame = frame;
  e.time_s = t;
  e.kind = EventKind::touch;
  e.touch.phase = phase;
  e.touch.touch_id = id;
  e.touch.point_table = p;
  return e;
}
Event object_event(std::int64_t frame, double t, EventKind kind, float x, float y, float yaw) {
  Event e;
  e.frame = frame;
  e.time_s = t;
  e.kind = kind;
  e.object.object_id = 5;
  e.object.model_id = 2;
  e.object.T_table_object = planar_pose(x, y, 0, yaw);
  return e;
}

}  // namespace

// Published events → bundles, value by value: positions normalised over the table area, y down
// from the far edge, velocities and accelerations by finite differences, angles clockwise.
TEST(Tuio, BundlesCarryTheEventsExactly) {
  Runtime rt(sim_table("", false));  // an empty table: no events of its own
  rt.start();
  Receiver rx;
  TuioConfig cfg;
  cfg.target = "127.0.0.1:" + std::to_string(rx.port());
  cfg.keepalive_s = 100;  // none in this test
  TuioOutput tuio(rt, cfg);
  rt.bus().publish({object_event(1, 1.0, EventKind::object_recognised, 0.0f, 0.05f, 0.3f),
                    touch_event(1, 1.0, TouchPhase::down, 1, {0.25f, -0.2f, 0})});
  rt.bus().publish({object_event(2, 1.1, EventKind::object_moved, 0.01f, 0.05f, 0.4f),
                    touch_event(2, 1.1, TouchPhase::move, 1, {0.26f, -0.2f, 0})});
  rt.bus().publish({touch_event(3, 1.2, TouchPhase::up, 1, {0.26f, -0.2f, 0})});
  ASSERT_TRUE(eventually([&] { return rx.bundles().size() >= 5; }, 10)) << rx.bundles().size() << " bundles";
  tuio.stop();
  rt.stop();
  const std::vector<Bundle> b = rx.bundles();
  ASSERT_EQ(b.size(), 5u);  // frame 1: 2Dcur + 2Dobj; frame 2: both; frame 3: 2Dcur
  // Float arithmetic on values of order 1: 1e-5.
  const double eps = 1e-5;
  // Frame 1. The object came first: session 1; the cursor session 2.
  const Bundle& cur1 = b[0].front().path == "/tuio/2Dcur" ? b[0] : b[1];
  const Bundle& obj1 = b[0].front().path == "/tuio/2Dcur" ? b[1] : b[0];
  for (const OscMessage& m : cur1) EXPECT_EQ(m.path, "/tuio/2Dcur");
  for (const OscMessage& m : obj1) EXPECT_EQ(m.path, "/tuio/2Dobj");
  ASSERT_NE(find(cur1, "source"), nullptr);
  EXPECT_EQ(find(cur1, "source")->text, "flowput");
  EXPECT_EQ(cur1.front().command, "source");
  EXPECT_EQ(cur1.back().command, "fseq");
  EXPECT_EQ(find(cur1, "alive")->args, std::vector<double>{2});
  ASSERT_EQ(sets(cur1).size(), 1u);
  const std::vector<double> c1 = sets(cur1)[0]->args;  // s x y X Y m
  ASSERT_EQ(c1.size(), 6u);
  EXPECT_EQ(c1[0], 2);
  EXPECT_NEAR(c1[1], (0.25 + 0.8) / 1.6, eps);
  EXPECT_NEAR(c1[2], (0.5 + 0.2) / 1.0, eps);
  EXPECT_NEAR(c1[3], 0, eps);
  EXPECT_EQ(find(cur1, "fseq")->args, std::vector<double>{1});
  const std::vector<double> o1 = sets(obj1)[0]->args;  // s i x y a X Y A m r
  ASSERT_EQ(o1.size(), 10u);
  EXPECT_EQ(o1[0], 1);
  EXPECT_EQ(o1[1], 2) << "class id = model id";
  EXPECT_NEAR(o1[2], 0.8 / 1.6, eps);
  EXPECT_NEAR(o1[3], 0.45, eps);
  EXPECT_NEAR(o1[4], 2 * M_PI - 0.3, 1e-4);  // clockwise in TUIO's y-down frame
  EXPECT_EQ(find(obj1, "fseq")->args, std::vector<double>{1}) << "both profiles of a frame share its fseq";
  // Frame 2: 1 cm to +x in 0.1 s.
  const Bundle& cur2 = b[2].front().path == "/tuio/2Dcur" ? b[2] : b[3];
  const Bundle& obj2 = b[2].front().path == "/tuio/2Dcur" ? b[3] : b[2];
  const std::vector<double> c2 = sets(cur2)[0]->args;
  EXPECT_NEAR(c2[1], (0.26 + 0.8) / 1.6, eps);
  EXPECT_NEAR(c2[3], 0.01 / 1.6 / 0.1, 1e-4);       // X: normalised units per second
  EXPECT_NEAR(c2[4], 0, 1e-4);                      // Y
  EXPECT_NEAR(c2[5], 0.01 / 1.6 / 0.1 / 0.1, 1e-3); // m: speed change per second
  EXPECT_EQ(find(cur2, "fseq")->args, std::vector<double>{2});
  const std::vector<double> o2 = sets(obj2)[0]->args;
  EXPECT_NEAR(o2[2], 0.81 / 1.6, eps);
  EXPECT_NEAR(o2[4], 2 * M_PI - 0.4, 1e-4);
  EXPECT_NEAR(o2[5], 0.01 / 1.6 / 0.1, 1e-4);
  EXPECT_NEAR(o2[7], -0.1 / (2 * M_PI) / 0.1, 1e-4);  // A: turns per second (clockwise is +, the yaw turned ccw)
  // Frame 3: the cursor is gone from alive, no set; the object was not in this frame.
  ASSERT_EQ(b[4].front().path, "/tuio/2Dcur");
  EXPECT_TRUE(find(b[4], "alive")->args.empty());
  EXPECT_TRUE(sets(b[4]).empty());
  EXPECT_EQ(find(b[4], "fseq")->args, std::vector<double>{3});
}

// Live: the simulated hand touches the table beside the car. The 2Dobj set puts the car where the
// simulator has it, the 2Dcur set the touch where the finger touched, fseq increases, the cursor
// leaves the alive list after the touch, and keep-alive bundles (fseq -1) keep the car alive.
TEST(Tuio, LiveTouchAndObjectMatchTheSimulator) {
  auto src = sim_table("objects:\n  - {name: car, model: toy_car, pose: [0.0, 0.05, 0]}\n"
                 "hands:\n  - name: right\n    side: south\n    touches:\n"
                 "      - {target: table, top: [0.25, -0.2], start: 1.8, dwell: 0.6}\n",
                 true);
  Runtime rt(std::move(src));
  rt.start();
  GrpcServerConfig g;
  g.listen = "127.0.0.1:0";
  GrpcServer grpc(rt, g);
  Receiver rx;
  TuioConfig cfg;
  cfg.target = "127.0.0.1:" + std::to_string(rx.port());
  cfg.keepalive_s = 0.5;
  TuioOutput tuio(rt, cfg);
  Client client({grpc.address(), {}, flowput::test::wait_s(30)});
  const std::string ply_path = (fs::temp_directory_path() / ("flowput_tuio_car_" + std::to_string(::getpid()) + ".ply")).string();
  save_ply(ply_path, sim::make_shape("toy_car"));
  const ModelInfo m = client.register_model_file("car", ply_path);
  fs::remove(ply_path);
  // Until 1 s after the touch's lift-off (scenario time 2.4 s + 0.3 s).
  ASSERT_TRUE(rt.wait_for_frames(0, flowput::test::wait_s(1)));
  ASSERT_TRUE(eventually([&] { return rt.sim_source()->last_frame_truth().timestamp_s > 3.7; }, 30));
  tuio.stop();
  grpc.shutdown();
  rt.stop();

  const std::vector<Bundle> b = rx.bundles();
  const TuioConfig& c = tuio.config();
  auto nx = [&](double x) { return (x - c.x_min) / (c.x_max - c.x_min); };
  auto ny = [&](double y) { return (c.y_max - y) / (c.y_max - c.y_min); };
  int car_sets = 0, touch_sets = 0, keepalive_with_car = 0;
  double car_session = -1;
  std::int32_t last_fseq_cur = 0, last_fseq_obj = 0;
  for (const Bundle& bundle : b) {
    ASSERT_FALSE(bundle.empty());
    const OscMessage* fseq = find(bundle, "fseq");
    ASSERT_NE(fseq, nullptr);
    ASSERT_NE(find(bundle, "alive"), nullptr);
    const auto f = static_cast<std::int32_t>(fseq->args.at(0));
    const bool cur = bundle.front().path == "/tuio/2Dcur";
    if (f != -1) {
      std::int32_t& last = cur ? last_fseq_cur : last_fseq_obj;
      EXPECT_GT(f, last) << "fseq increases";
      last = f;
    }
    for (const OscMessage* s : sets(bundle)) {
      if (!cur) {
        // The car stands still at (0, 5 cm), yaw 0: within 3 mm (the settled tracker, §8.2) and 2°.
        EXPECT_EQ(s->args[1], m.id);
        EXPECT_NEAR(s->args[2], nx(0.0), 0.003 / 1.6);
        EXPECT_NEAR(s->args[3], ny(0.05), 0.003 / 1.0);
        EXPECT_LT(std::min(s->args[4], 2 * M_PI - s->args[4]), 0.035);
        car_session = s->args[0];
        ++car_sets;
      } else if (std::abs(s->args[1] - nx(0.25)) < 0.02 && std::abs(s->args[2] - ny(-0.2)) < 0.03) {
        // The touch where the finger touched (the simulator's contact point, z = 0 on the table):
        // 8 mm, half a fingertip, as in touch_test.cpp.
        EXPECT_NEAR(s->args[1], nx(0.25), 0.008 / 1.6);
        EXPECT_NEAR(s->args[2], ny(-0.2), 0.008 / 1.0);
        EXPECT_TRUE(std::isfinite(s->args[3]) && std::isfinite(s->args[4]) && std::isfinite(s->args[5]));
        ++touch_sets;
      }
    }
    if (!cur && f == -1 && car_session >= 0) {
      const auto& alive = find(bundle, "alive")->args;
      keepalive_with_car += std::find(alive.begin(), alive.end(), car_session) != alive.end();
    }
  }
  EXPECT_GE(car_sets, 1);
  EXPECT_GE(touch_sets, 10) << "a 0.6 s touch at 30 Hz gives about 18 frames down";
  EXPECT_GE(keepalive_with_car, 1);
  // After lift-off the last cursor bundle's alive list is empty.
  for (auto it = b.rbegin(); it != b.rend(); ++it)
    if (it->front().path == "/tuio/2Dcur") {
      EXPECT_TRUE(find(*it, "alive")->args.empty());
      break;
    }
  EXPECT_EQ(tuio.stats().send_errors, 0u);
}

// `--tuio HOST:PORT,x0,y0,x1,y1`: a receiver sees the coordinates over that area, not the table map's.
TEST(Tuio, TheAreaOfTheSpecScalesTheCoordinates) {
  Runtime rt(sim_table("", false));
  rt.start();
  Receiver rx;
  TuioConfig cfg = parse_tuio_spec("127.0.0.1:" + std::to_string(rx.port()) + ",-0.2,-0.1,0.3,0.4");
  EXPECT_EQ(cfg.target, "127.0.0.1:" + std::to_string(rx.port()));
  cfg.keepalive_s = 100;
  TuioOutput tuio(rt, cfg);
  // x 0.0 is 0.2 m into the 0.5 m wide area: 0.4; y 0.3 is 0.1 m below its far edge 0.4 of 0.5 m: 0.2.
  rt.bus().publish({touch_event(1, 1.0, TouchPhase::down, 1, {0.0f, 0.3f, 0})});
  // Outside the area: beyond 0..1 (x (0.5 + 0.2) / 0.5 = 1.4, y (0.4 + 0.35) / 0.5 = 1.5), not clamped.
  rt.bus().publish({touch_event(2, 1.1, TouchPhase::move, 1, {0.5f, -0.35f, 0})});
  ASSERT_TRUE(eventually([&] { return rx.bundles().size() >= 2; }, 10)) << rx.bundles().size() << " bundles";
  tuio.stop();
  rt.stop();
  const std::vector<Bundle> b = rx.bundles();
  ASSERT_EQ(sets(b[0]).size(), 1u);
  ASSERT_EQ(sets(b[1]).size(), 1u);
  const double eps = 1e-5;  // float arithmetic on values of order 1
  EXPECT_NEAR(sets(b[0])[0]->args[1], 0.4, eps);
  EXPECT_NEAR(sets(b[0])[0]->args[2], 0.2, eps);
  EXPECT_NEAR(sets(b[1])[0]->args[1], 1.4, eps);
  EXPECT_NEAR(sets(b[1])[0]->args[2], 1.5, eps);
  EXPECT_NEAR(tuio.normalised({0.3f, -0.1f, 0}).x(), 1.0, eps);
  EXPECT_NEAR(tuio.normalised({0.3f, -0.1f, 0}).y(), 1.0, eps);
}

TEST(Tuio, BadTargetsAreRefused) {
  Runtime rt(sim_table("", false));
  for (const std::string t : {"nohost", ":3333", "127.0.0.1:", "127.0.0.1:99999", "127.0.0.1:33a"}) {
    TuioConfig cfg;
    cfg.target = t;
    try {
      TuioOutput out(rt, cfg);
      ADD_FAILURE() << t << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("--tuio " + t), std::string::npos) << e.what();
    }
  }
}
#endif
