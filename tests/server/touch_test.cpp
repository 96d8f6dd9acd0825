// Touches in the running system, end to end over real gRPC on loopback: the simulated hand touches
// a registered model's region and the table; the client hears DOWN ... UP with the region's name,
// the object's id and object-frame coordinates, checked against the simulator's contact ground
// truth. Bad touch regions are refused with a reason and lose nothing.
#include <gtest/gtest.h>
#include <grpcpp/grpcpp.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "core/error.hpp"
#include "flowput/v1/models.grpc.pb.h"
#include "io/mesh_io.hpp"
#include "sensor/sim_source.hpp"
#include "server/client.hpp"
#include "server/grpc_server.hpp"
#include "server/runtime.hpp"
#include "server/server_config.hpp"
#include "sim/shapes.hpp"
#include "sim/simulator.hpp"
#include "served.hpp"
#include "test_wait.hpp"

namespace fs = std::filesystem;
namespace v1 = ::flowput::v1;
using namespace flowput;
using namespace flowput::server;
using namespace std::chrono_literals;
using flowput::test::Served;

namespace {

// The toy car standing at (0, 5 cm); the right hand touches its roof at t = 1.6 s and the table at
// t = 3.2 s (the scenario's clock; both `later` seconds later), 0.6 s each.
constexpr double kTableStart = 3.2;
sim::Scenario touch_scenario(double later = 0) {
  const std::string roof = std::to_string(1.6 + later), table = std::to_string(kTableStart + later);
  const std::string yaml =
      "name: server_touch_test\nframes: 100000\ntable: {size: [1.6, 1.0], base: wood}\nobjects:\n"
      "  - {name: car, model: toy_car, pose: [0.0, 0.05, 0]}\n"
      "hands:\n  - name: right\n    side: south\n    offset: 0.05\n    touches:\n"
      "      - {target: car, top: [-0.011, 0.0], start: " + roof + ", dwell: 0.6}\n"
      "      - {target: table, top: [0.25, -0.2], start: " + table + ", dwell: 0.6}\n";
  return sim::parse_scenario(yaml, "server_touch_test.yaml", fs::temp_directory_path());
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

std::string car_ply() {
  const fs::path p = fs::temp_directory_path() / ("flowput_touch_test_car_" + std::to_string(::getpid()) + ".ply");
  save_ply(p.string(), sim::make_shape("toy_car"));
  std::string bytes = read_text(p);
  fs::remove(p);
  return bytes;
}

// The shipped region file of the toy car (roof, four tires, bonnet: docs/TOUCH.md).
std::string car_regions() { return read_text(fs::path(FLOWPUT_SOURCE_DIR) / "scenarios/regions/toy_car.regions.json"); }

std::unique_ptr<sensor::SimSource> sim_source(bool real_time, double later = 0) {
  sensor::SimSourceConfig c;
  c.real_time = real_time;
  return std::make_unique<sensor::SimSource>(touch_scenario(later), c);
}

// The ground-truth contact of the frame at pipeline time t (no source restart: pipeline time is the
// scenario's clock), when the finger touches there.
std::optional<TouchContactGt> truth_at(const sim::Simulator& sim, double t) {
  const BopFrame f = sim.frame(static_cast<int>(std::lround(t * sim.scenario().fps)));
  for (const TouchContactGt& c : f.contacts)
    if (c.touching) return c;
  return std::nullopt;
}

}  // namespace

TEST(ServerTouch, RegionTouchAndTableTouchReachTheClient) {
  // The touches 0.6 s later than the scenario's defaults: room for the car's recognition on a
  // loaded machine before the finger lands on it.
  const double later = 0.6;
  auto src = sim_source(true, later);
  const sim::Simulator truth(touch_scenario(later));
  Served s(std::move(src));
  Client client(s.options());
  auto stream = client.subscribe(false, true, true);
  const ModelInfo m = client.register_model_bytes("car", car_ply(), "ply", "m", false, car_regions());
  ASSERT_EQ(m.regions.regions.size(), 3u);
  EXPECT_EQ(m.regions.regions[0].name, "roof");

  // Read until the table touch is up, or 25 s (the scenario needs 4 s).
  std::atomic<bool> reading{true};
  std::thread guard([&] {
    for (int i = 0; i < 250 && reading; ++i) std::this_thread::sleep_for(flowput::test::wait_ms(100));
    if (reading) stream->cancel();
  });
  int car_object = 0;
  std::map<int, std::vector<TouchInfo>> touches;  // touch id -> its events in order
  std::vector<std::pair<double, TouchInfo>> timed;
  Event e;
  bool table_up = false;
  while (!table_up && stream->next(e)) {
    if (e.kind == EventKind::object_recognised) car_object = e.object.object_id;
    if (e.kind != EventKind::touch) continue;
    touches[e.touch.touch_id].push_back(e.touch);
    timed.emplace_back(e.time_s, e.touch);
    table_up = e.touch.phase == TouchPhase::up && e.touch.object_id == 0 && e.time_s > kTableStart + later;
  }
  reading = false;
  guard.join();
  ASSERT_TRUE(table_up) << "no table touch up; " << touches.size() << " touches heard"
                        << (stream->error() ? std::string(", ") + stream->error()->what() : std::string());
  ASSERT_NE(car_object, 0) << "the car was never recognised";

  // Every touch goes DOWN, MOVE ..., UP; exactly one on the car (its roof) and at least one on the
  // table, the table one where the hand touched it.
  int on_car = 0, on_table = 0;
  for (const auto& [id, ev] : touches) {
    ASSERT_GE(ev.size(), 2u) << "touch " << id;
    EXPECT_EQ(ev.front().phase, TouchPhase::down) << "touch " << id;
    EXPECT_EQ(ev.back().phase, TouchPhase::up) << "touch " << id;
    for (size_t k = 1; k + 1 < ev.size(); ++k) EXPECT_EQ(ev[k].phase, TouchPhase::move) << "touch " << id;
    for (const TouchInfo& t : ev) {
      EXPECT_EQ(t.object_id, ev.front().object_id) << "a touch stays on its surface";
      EXPECT_TRUE(t.element_id.empty());
      EXPECT_FALSE(t.element_pixel);
    }
    if (ev.front().object_id == car_object) {
      ++on_car;
      EXPECT_EQ(ev.front().region, "roof");
      EXPECT_EQ(ev.front().model_id, m.id);
      EXPECT_EQ(ev.front().model_name, "car");
      EXPECT_GT(ev.front().normal_table.z(), 0.8f) << "the roof faces up";
    } else {
      EXPECT_EQ(ev.front().object_id, 0);
      EXPECT_EQ(ev.front().model_id, 0);
      EXPECT_TRUE(ev.front().region.empty());
      // Known limit (docs/TOUCH.md): curled fingers may now and then touch the table near a low
      // object; the test's table touch is the one where the finger was sent.
      if ((ev.front().point_table - Eigen::Vector3f(0.25f, -0.2f, 0)).norm() < 0.03f) ++on_table;
    }
  }
  EXPECT_EQ(on_car, 1);
  EXPECT_GE(on_table, 1);

  // Positions against the ground truth, on frames where the finger touches: within 8 mm — half a
  // fingertip (the simulator's is 16 mm), as in tests/touch (the touch module's own accuracy on
  // tops is ~1.6 mm σ; the tracked pose adds its own millimetres in the object frame).
  int checked_car = 0, checked_table = 0;
  for (const auto& [t, touch] : timed) {
    const bool car = touch.object_id == car_object;
    if (touch.phase != TouchPhase::move || (car ? checked_car : checked_table) >= 5) continue;
    const auto gt = truth_at(truth, t);
    if (!gt) continue;
    if (car) {
      ASSERT_EQ(gt->surface, "object");
      EXPECT_LT((touch.point_object - gt->point_object).norm(), 0.008f)
          << "object frame: reported " << touch.point_object.transpose() << ", true " << gt->point_object.transpose();
      EXPECT_LT((touch.point_table - gt->point_table).norm(), 0.008f);
      ++checked_car;
    } else if ((touch.point_table - Eigen::Vector3f(0.25f, -0.2f, 0)).norm() < 0.03f) {
      ASSERT_EQ(gt->surface, "table");
      EXPECT_LT((touch.point_table - gt->point_table).norm(), 0.008f)
          << "table frame: reported " << touch.point_table.transpose() << ", true " << gt->point_table.transpose();
      EXPECT_NEAR(touch.point_table.z(), 0.0f, 0.002f) << "on the table surface";
      ++checked_table;
    }
  }
  EXPECT_GE(checked_car, 3);
  EXPECT_GE(checked_table, 3);

  // Touch time is reported in the status.
  const RuntimeStatus st = client.status();
  EXPECT_GT(st.median.touch_ms, 0.0);
}

// An object-only subscriber hears no touch events; a touch-only one no object events.
TEST(ServerTouch, SubscriptionsGetTheKindsTheyAskFor) {
  Served s(sim_source(false));
  Client client(s.options());
  auto objects = client.subscribe(false, true, false);
  auto touches = client.subscribe(false, false, true);
  ASSERT_TRUE([&] {
    for (int i = 0; i < 100 && s.rt->bus().subscribers() < 2; ++i) std::this_thread::sleep_for(flowput::test::wait_ms(20));
    return s.rt->bus().subscribers() == 2;
  }());
  std::vector<Event> batch(4);
  batch[0].kind = EventKind::object_moved;
  batch[1].kind = EventKind::touch;
  batch[1].touch.touch_id = 7;
  batch[1].touch.region = "roof";
  batch[2].kind = EventKind::object_lost;
  batch[3].kind = EventKind::touch;
  batch[3].touch.phase = TouchPhase::up;
  batch[3].touch.touch_id = 7;
  s.rt->bus().publish(batch);
  Event e;
  ASSERT_TRUE(objects->next(e));
  EXPECT_EQ(e.kind, EventKind::object_moved);
  ASSERT_TRUE(objects->next(e));
  EXPECT_EQ(e.kind, EventKind::object_lost);
  ASSERT_TRUE(touches->next(e));
  EXPECT_EQ(e.kind, EventKind::touch);
  EXPECT_EQ(e.touch.touch_id, 7);
  EXPECT_EQ(e.touch.region, "roof");
  EXPECT_EQ(e.touch.phase, TouchPhase::down);
  ASSERT_TRUE(touches->next(e));
  EXPECT_EQ(e.touch.phase, TouchPhase::up);
  EXPECT_EQ(e.sequence, 4u) << "one sequence over all kinds: the touch-only client sees 2 and 4";
}

// Bad regions: INVALID_ARGUMENT with a reason naming what; nothing registered is lost, and the name
// of a refused model stays free.
TEST(ServerTouch, BadRegionsAreRefusedWithAReason) {
  Served s(sim_source(false));
  Client client(s.options());
  const std::string ply = car_ply();
  client.register_model_bytes("car", ply, "ply", "m", false, car_regions());
  auto expect = [&](auto&& call, const std::string& says) {
    try {
      call();
      ADD_FAILURE() << "accepted; expected INVALID_ARGUMENT saying '" << says << "'";
    } catch (const ClientError& e) {
      EXPECT_EQ(e.code_name(), "INVALID_ARGUMENT") << e.what();
      EXPECT_NE(e.message().find(says), std::string::npos) << e.what();
    }
  };
  auto reg = [&](const std::string& json) { return [&, json] { client.register_model_bytes("car2", ply, "ply", "m", false, json); }; };
  expect(reg("{\"format_version\": 1, \"regions\": [{\"name\": \"roof\""), "regions_json");                 // malformed JSON
  expect(reg("{\"format_version\": 1, \"regions\": [{\"name\": \"roof\", \"colour\": 3}]}"), "colour");     // unknown key
  expect(reg("{\"format_version\": 1, \"regions\": [{\"name\": \"door\", \"triangles\": [999999]}]}"), "triangle 999999");
  expect(reg("{\"format_version\": 1, \"regions\": [{\"name\": \"badge\", \"samples\": [9999999]}]}"), "sample 9999999");
  expect(reg("{\"format_version\": 1, \"regions\": [{\"name\": \"a\", \"triangles\": [1]}, {\"name\": \"a\", \"triangles\": [2]}]}"),
         "used twice");
  expect(reg("{\"format_version\": 1, \"regions\": [{\"name\": \"a\", \"spheres\": [{\"center\": [0, 0, 0], \"radius\": 0}]}]}"), "radius");

  // Regions one by one in the gRPC message (what the client library does not send).
  auto channel = grpc::CreateChannel(s.address, grpc::InsecureChannelCredentials());
  auto stub = v1::Models::NewStub(channel);
  auto raw = [&](auto&& fill, const std::string& says) {
    grpc::ClientContext ctx;
    v1::RegisterModelRequest req;
    req.set_name("car3");
    req.set_mesh_data(ply);
    req.set_format("ply");
    fill(*req.add_regions());
    v1::RegisterModelResponse resp;
    const grpc::Status st = stub->RegisterModel(&ctx, req, &resp);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
    EXPECT_NE(st.error_message().find(says), std::string::npos) << st.error_message();
  };
  raw([](v1::TouchRegion& r) { r.set_name("door"); r.add_triangles(4000000000u); }, "triangle 4000000000");
  raw([](v1::TouchRegion& r) { r.set_name("door"); r.add_triangles(123456); }, "does not exist");
  raw([](v1::TouchRegion& r) {
    r.set_name("box");
    r.add_boxes()->mutable_min()->set_x(std::nan(""));
  }, "NaN");
  raw([](v1::TouchRegion& r) {
    r.set_name("box");
    v1::RegionBox* b = r.add_boxes();
    b->mutable_min()->set_x(0.1);
    b->mutable_max()->set_x(0.0);
  }, "min <= max");
  raw([](v1::TouchRegion& r) { r.set_name(""); r.add_triangles(1); }, "name");

  // Nothing lost: the car with its three regions is still there; car2 and car3 are not.
  const auto models = client.list_models();
  ASSERT_EQ(models.size(), 1u);
  EXPECT_EQ(models[0].name, "car");
  EXPECT_EQ(models[0].regions.regions.size(), 3u);
  // A good one by message: a triangle region, given back as sent.
  grpc::ClientContext ctx;
  v1::RegisterModelRequest req;
  req.set_name("car3");
  req.set_mesh_data(ply);
  req.set_format("ply");
  v1::TouchRegion* r = req.add_regions();
  r->set_name("door");
  r->add_triangles(12);
  r->add_triangles(13);
  v1::RegisterModelResponse resp;
  ASSERT_TRUE(stub->RegisterModel(&ctx, req, &resp).ok());
  ASSERT_EQ(resp.model().regions_size(), 1);
  EXPECT_EQ(resp.model().regions(0).name(), "door");
  EXPECT_EQ(resp.model().regions(0).triangles_size(), 2);
}

// The state file keeps the regions: a restarted server has them (and names touches with them).
TEST(ServerTouch, StateFileKeepsRegions) {
  const fs::path state = fs::temp_directory_path() / ("flowput_touch_state_" + std::to_string(::getpid()) + ".json");
  fs::remove(state);
  std::vector<touch::TouchRegion> before;
  {
    Served s(sim_source(false), {}, {}, state);
    before = Client(s.options()).register_model_bytes("car", car_ply(), "ply", "m", false, car_regions()).regions.regions;
  }
  {
    Served s(sim_source(false), {}, {}, state);
    const auto models = Client(s.options()).list_models();
    ASSERT_EQ(models.size(), 1u);
    const auto& after = models[0].regions.regions;
    ASSERT_EQ(after.size(), before.size());
    for (size_t k = 0; k < after.size(); ++k) {
      EXPECT_EQ(after[k].name, before[k].name);
      ASSERT_EQ(after[k].boxes.size(), before[k].boxes.size());
      for (size_t b = 0; b < after[k].boxes.size(); ++b) {
        // Written as JSON floats and read back: the same to float precision.
        EXPECT_LT((after[k].boxes[b].min - before[k].boxes[b].min).norm(), 1e-6f);
        EXPECT_LT((after[k].boxes[b].max - before[k].boxes[b].max).norm(), 1e-6f);
      }
    }
  }
  fs::remove_all(state.string() + ".models");
  fs::remove(state);
}

// Regions replaced while the server runs: the next touch is named by the new file's region; a
// refused replacement (an unknown triangle, an unknown model) changes nothing, neither the regions
// in use nor those kept in the state file, which a restarted server reads back.
TEST(ServerTouch, RegionsReplacedWhileRunningNameTheNextTouch) {
  const fs::path state = fs::temp_directory_path() / ("flowput_touch_set_regions_" + std::to_string(::getpid()) + ".json");
  fs::remove(state);
  fs::remove_all(state.string() + ".models");
  // The shipped file with the roof renamed: the same box, another name, so a touch named "top"
  // can only come from the replacement.
  std::string renamed = car_regions();
  const auto at = renamed.find("\"roof\"");
  ASSERT_NE(at, std::string::npos);
  renamed.replace(at, 6, "\"top\"");
  const double later = 0.6;
  {
    Served s(sim_source(true, later), {}, {}, state);
    Client client(s.options());
    auto stream = client.subscribe(false, false, true);
    ASSERT_EQ(client.register_model_bytes("car", car_ply(), "ply", "m", false, car_regions()).regions.regions[0].name, "roof");
    const ModelInfo replaced = client.set_model_regions("car", renamed);
    ASSERT_EQ(replaced.regions.regions.size(), 3u);
    EXPECT_EQ(replaced.regions.regions[0].name, "top");
    auto refused = [&](const std::string& model, const std::string& json, const std::string& code, const std::string& says) {
      try {
        client.set_model_regions(model, json);
        ADD_FAILURE() << "accepted; expected " << code << " saying '" << says << "'";
      } catch (const ClientError& e) {
        EXPECT_EQ(e.code_name(), code) << e.what();
        EXPECT_NE(e.message().find(says), std::string::npos) << e.what();
      }
    };
    refused("car", R"({"format_version": 1, "regions": [{"name": "door", "triangles": [999999]}]})", "INVALID_ARGUMENT", "triangle 999999");
    refused("car", R"({"format_version": 1, "regions": [{"name": "badge", "samples": [9999999]}]})", "INVALID_ARGUMENT", "sample 9999999");
    refused("van", renamed, "NOT_FOUND", "model 'van' is not registered");
    const auto models = client.list_models();
    ASSERT_EQ(models.size(), 1u);
    ASSERT_EQ(models[0].regions.regions.size(), 3u);
    EXPECT_EQ(models[0].regions.regions[0].name, "top") << "a refused replacement keeps the regions before it";

    // The roof touch (at 1.6 s + later on the scenario's clock), within 25 s.
    std::atomic<bool> reading{true};
    std::thread guard([&] {
      for (int i = 0; i < 250 && reading; ++i) std::this_thread::sleep_for(flowput::test::wait_ms(100));
      if (reading) stream->cancel();
    });
    std::string region;
    Event e;
    while (stream->next(e)) {
      if (e.kind != EventKind::touch || e.touch.phase != TouchPhase::down || e.touch.object_id == 0) continue;
      region = e.touch.region;
      break;
    }
    reading = false;
    guard.join();
    EXPECT_EQ(region, "top") << "the touch on the roof, named by the replaced regions";
  }
  {
    Served s(sim_source(false), {}, {}, state);
    const auto models = Client(s.options()).list_models();
    ASSERT_EQ(models.size(), 1u);
    ASSERT_EQ(models[0].regions.regions.size(), 3u);
    EXPECT_EQ(models[0].regions.regions[0].name, "top") << "the state file keeps the replaced regions";
  }
  fs::remove_all(state.string() + ".models");
  fs::remove(state);
}

#ifdef FLOWPUT_PYTHON3
// The Python client receives the touch on the roof with its region's name.
TEST(ServerTouch, PythonClientHearsTheRoofTouch) {
  // The touches 3 s later: Python takes a second or two to start and register the car.
  Served s(sim_source(true, 3.0));
  const fs::path ply = fs::temp_directory_path() / ("flowput_touch_py_car_" + std::to_string(::getpid()) + ".ply");
  std::ofstream(ply, std::ios::binary) << car_ply();
  const fs::path out = ply.string() + ".out";
  // 30 events: the car's recognition, then the roof touch (about 20 events: down, moves, up).
  const std::string cmd = "timeout " + std::to_string(static_cast<int>(flowput::test::wait_s(60))) + " " + std::string(FLOWPUT_PYTHON3) + " " + FLOWPUT_PYTHON_DIR + "/client_example.py --address " +
                          s.address + " --model car=" + ply.string() + " --regions " + FLOWPUT_SOURCE_DIR +
                          "/scenarios/regions/toy_car.regions.json --touches --events 30 > " + out.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  const std::string text = read_text(out);
  EXPECT_EQ(rc, 0) << text;
  EXPECT_NE(text.find("3 touch regions"), std::string::npos) << text;
  EXPECT_NE(text.find("touch DOWN"), std::string::npos) << text;
  EXPECT_NE(text.find("(car) region 'roof'"), std::string::npos) << text;
  EXPECT_NE(text.find("touch UP"), std::string::npos) << text;
  fs::remove(ply);
  fs::remove(out);
}
// The Python client replaces a model's regions (Models/SetModelRegions) and hears a refusal with
// the server's reason; the C++ client then lists the replaced regions.
TEST(ServerTouch, PythonClientReplacesRegions) {
  Served s(sim_source(false));
  Client client(s.options());
  client.register_model_bytes("car", car_ply(), "ply", "m", false, car_regions());
  const fs::path out = fs::temp_directory_path() / ("flowput_touch_py_regions_" + std::to_string(::getpid()) + ".out");
  const std::string script =
      "import sys, grpc\n"
      "from flowput_client import FlowPut\n"
      "fp = FlowPut(sys.argv[1])\n"
      "m = fp.set_model_regions('car', '{\\\"format_version\\\": 1, \\\"regions\\\": [{\\\"name\\\": \\\"door\\\", \\\"triangles\\\": [3, 4]}]}')\n"
      "print('regions', [r.name for r in m.regions])\n"
      "try:\n"
      "    fp.set_model_regions('car', '{\\\"format_version\\\": 1, \\\"regions\\\": [{\\\"name\\\": \\\"x\\\", \\\"triangles\\\": [999999]}]}')\n"
      "except grpc.RpcError as e:\n"
      "    print('refused', e.code().name, e.details())\n";
  const fs::path py = out.string() + ".py";
  std::ofstream(py) << script;
  const std::string cmd = "PYTHONPATH=" + std::string(FLOWPUT_PYTHON_DIR) + " timeout " + std::to_string(static_cast<int>(flowput::test::wait_s(60))) + " " +
                          std::string(FLOWPUT_PYTHON3) + " " + py.string() + " " + s.address + " > " + out.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  const std::string text = read_text(out);
  EXPECT_EQ(rc, 0) << text;
  EXPECT_NE(text.find("regions ['door']"), std::string::npos) << text;
  EXPECT_NE(text.find("refused INVALID_ARGUMENT"), std::string::npos) << text;
  EXPECT_NE(text.find("triangle 999999 does not exist"), std::string::npos) << text;
  const auto models = client.list_models();
  ASSERT_EQ(models.size(), 1u);
  ASSERT_EQ(models[0].regions.regions.size(), 1u);
  EXPECT_EQ(models[0].regions.regions[0].name, "door");
  EXPECT_EQ(models[0].regions.regions[0].triangles, (std::vector<int>{3, 4}));
  fs::remove(py);
  fs::remove(out);
}
#endif

// The touch settings in the server's config file map onto the touch module's configs; unknown
// keys and a reversed hysteresis are errors naming the file.
TEST(ServerTouch, ConfigFileTouchSection) {
  const fs::path file = fs::temp_directory_path() / ("flowput_touch_config_" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(file) << "touch: {down_sigmas: 1.5, up_sigmas: 4, frames_to_down: 3, beta: 20, fingertip_radius: 0.01,"
                          " frames_to_up_unseen: 6, lift_radius: 0.02, body_touch_distance: 0.03}\n";
  const ServerConfig c = load_server_config(file);
  EXPECT_EQ(c.touch.tracker.down_sigmas, 1.5f);
  EXPECT_EQ(c.touch.tracker.up_sigmas, 4.0f);
  EXPECT_EQ(c.touch.tracker.frames_to_down, 3);
  EXPECT_EQ(c.touch.tracker.frames_to_up, touch::TouchTrackerConfig{}.frames_to_up) << "unset keys keep their defaults";
  EXPECT_EQ(c.touch.tracker.beta, 20.0f);
  EXPECT_EQ(c.touch.contacts.fingertip_radius, 0.01f);
  EXPECT_EQ(c.touch.tracker.frames_to_up_unseen, 6);
  EXPECT_EQ(c.touch.tracker.lift_radius, 0.02f);
  EXPECT_EQ(c.touch.tracker.body_touch_distance, 0.03f);
  // Each bad file is refused with the file's name and the key at fault. The last passes the
  // file's ranges (each area within 0..0.01 m², in order) and is the touch module's own check
  // (touch::check_config: a fingertip's maximum area must be positive).
  const std::vector<std::pair<std::string, std::string>> bad_files = {{"touch: {down_sigma: 1}\n", "down_sigma"},
                                                                      {"touch: {down_sigmas: 3, up_sigmas: 2}\n", "up_sigmas"},
                                                                      {"touch: {frames_to_up: 0}\n", "frames_to_up"},
                                                                      {"touch: {lift_radius: 0}\n", "lift_radius"},
                                                                      {"touch: {min_tip_area: 0, max_tip_area: 0}\n", "max_tip_area"}};
  for (const auto& [bad, key] : bad_files) {
    std::ofstream(file) << bad;
    try {
      load_server_config(file);
      ADD_FAILURE() << bad << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
  fs::remove(file);
}

