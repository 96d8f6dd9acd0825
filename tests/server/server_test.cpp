// The running system end to end, over real gRPC connections on loopback (a free port each): the
// simulator's ground truth is what recognition and moves are checked against.
#include <gtest/gtest.h>

#include <algorithm>
#include <grpcpp/grpcpp.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "served.hpp"
#include "test_wait.hpp"
#include "core/error.hpp"
#include "flowput/v1/elements.grpc.pb.h"
#include "flowput/v1/events.grpc.pb.h"
#include "flowput/v1/models.grpc.pb.h"
#include "flowput/v1/simulation.grpc.pb.h"
#include "flowput/v1/surface.grpc.pb.h"
#include "io/mesh_io.hpp"
#include "sensor/replay_source.hpp"
#include "sensor/sim_source.hpp"
#include "server/client.hpp"
#include "server/grpc_server.hpp"
#include "server/runtime.hpp"
#include "server/thread_priority.hpp"
#include "sim/shapes.hpp"

namespace fs = std::filesystem;
namespace v1 = ::flowput::v1;
using namespace flowput;
using namespace flowput::server;
using namespace std::chrono_literals;

extern char** environ;

namespace {

// One toy car on the bare table; with a path it drives 40 cm along x from t = 1 s at 10 cm/s.
sim::Scenario car_scenario(bool path, int frames = 100000) {
  std::string yaml = "name: server_test\nframes: " + std::to_string(frames) +
                     "\ntable: {size: [1.6, 1.0], base: wood}\nobjects:\n  - name: car\n    model: toy_car\n";
  yaml += path ? "    path: {waypoints: [[-0.2, 0.0], [0.2, 0.0]], speed: 0.1, start: 1.0}\n" : "    pose: [0.0, 0.05, 0]\n";
  yaml += "hands:\n  - {name: right, side: south, touches: [{target: table, top: [0.3, -0.2], start: 1000}]}\n";
  return sim::parse_scenario(yaml, "server_test.yaml", fs::temp_directory_path());
}


std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

// The toy car's mesh as a PLY file's bytes (what an application would send).
std::string car_ply(float scale = 1.0f) {
  TriangleMesh m = sim::make_shape("toy_car");
  for (auto& v : m.vertices) v *= scale;
  const fs::path p = fs::temp_directory_path() / ("flowput_server_test_car_" + std::to_string(::getpid()) + ".ply");
  save_ply(p.string(), m);
  std::string bytes = read_bytes(p);
  fs::remove(p);
  return bytes;
}

std::unique_ptr<sensor::SimSource> sim_source(bool path, bool real_time = true) {
  sensor::SimSourceConfig c;
  c.real_time = real_time;
  return std::make_unique<sensor::SimSource>(car_scenario(path), c);
}

using flowput::test::eventually;
using flowput::test::Served;

}  // namespace

// Register a model from mesh bytes; the simulated path carries the car 40 cm; the client hears it
// recognised, then moving, each reported pose where the simulator had it at that time.
TEST(Server, RecognisesAndFollowsTheSimulatedCar) {
  auto src = sim_source(true);
  const sim::Simulator& truth = src->simulator();
  Served s(std::move(src));
  Client client(s.options());
  auto stream = client.subscribe();
  const ModelInfo m = client.register_model_bytes("car", car_ply(), "ply");
  EXPECT_EQ(m.name, "car");
  EXPECT_NEAR(m.bounds.size().x(), 0.143, 0.002);  // the shipped toy car is 14.3 cm long (SCENARIOS.md)
  ASSERT_EQ(client.list_models().size(), 1u);

  Event e;
  std::vector<Event> got;
  std::vector<Eigen::Vector3f> velocities;
  std::uint64_t last_sequence = 0;
  while (stream->next(e)) {
    EXPECT_GT(e.sequence, last_sequence);
    last_sequence = e.sequence;
    got.push_back(e);
    // Mid-path (constant 10 cm/s along +x): the velocity the projector output predicts with.
    const float x = e.object.T_table_object.translation().x();
    if (x > -0.05f && x < 0.12f)
      for (const ObjectInfo& o : s.rt->tracked_objects()) velocities.push_back(o.velocity);
    if (x > 0.17f || got.size() > 400) break;
  }
  ASSERT_FALSE(got.empty()) << (stream->error() ? stream->error()->what() : "");
  EXPECT_EQ(got.front().kind, EventKind::object_recognised);
  EXPECT_EQ(got.front().object.model_name, "car");
  EXPECT_EQ(got.front().object.model_id, m.id);
  int moved = 0;
  float worst_m = 0, worst_deg = 0;
  for (const Event& ev : got) {
    EXPECT_EQ(ev.object.object_id, got.front().object.object_id) << "one car, one id";
    EXPECT_NE(ev.kind, EventKind::object_lost);
    // The event's time is the frame's scenario time (no restart: no offset), so each served pose
    // is compared with the simulator's at that frame: §8.2's 3 mm and 5° (the README's claim for
    // tracking) plus a margin of 1.5 mm and 1° for the served pose being one frame's, unsmoothed
    // (its ICP noise, ≈ 1 mm, not averaged away).
    const Pose T = truth.state_at(ev.time_s).T_table_object[0];
    const float dt = translation_distance(T, ev.object.T_table_object);
    const float dr = rotation_distance(T, ev.object.T_table_object) * 180.0f / static_cast<float>(M_PI);
    worst_m = std::max(worst_m, dt), worst_deg = std::max(worst_deg, dr);
    EXPECT_LT(dt, 0.0045f) << "event " << ev.sequence << " at t " << ev.time_s;
    EXPECT_LT(dr, 6.0f) << "event " << ev.sequence << " at t " << ev.time_s;
    moved += ev.kind == EventKind::object_moved;
  }
  std::printf("served car poses: worst %.2f mm, %.2f deg over %zu events\n", worst_m * 1e3f, worst_deg, got.size());
  EXPECT_GE(moved, 10) << "40 cm in 2 mm steps gives many moves";
  // The fitted velocity, median over the mid-path samples: 0.1 m/s along x. 2 cm/s of tolerance:
  // a 0.15 s line fit through poses with ~1 mm of per-frame ICP noise is good to ~1 cm/s.
  ASSERT_GE(velocities.size(), 5u);
  std::vector<float> vx, vy;
  for (const auto& v : velocities) vx.push_back(v.x()), vy.push_back(v.y());
  std::nth_element(vx.begin(), vx.begin() + vx.size() / 2, vx.end());
  std::nth_element(vy.begin(), vy.begin() + vy.size() / 2, vy.end());
  EXPECT_NEAR(vx[vx.size() / 2], 0.10f, 0.02f);
  EXPECT_NEAR(vy[vy.size() / 2], 0.0f, 0.02f);
  EXPECT_GT(got.back().object.T_table_object.translation().x(), 0.17f);

  const RuntimeStatus st = client.status();
  EXPECT_EQ(st.source.description, "sim:server_test");
  EXPECT_EQ(st.source.status.state, sensor::SourceState::running);
  EXPECT_GT(st.frames_processed, 30);
  EXPECT_GT(st.median.total_ms, 0);
  ASSERT_EQ(st.objects.size(), 1u);
  EXPECT_EQ(st.subscribers, 1u);
}

// The Simulation service moves the object; the event follows it.
// SubscribeBatches (what the C++ client reads) carries exactly Subscribe's events, in the same
// order, only several to a message: two raw streams side by side while the car drives; over the
// sequence numbers both saw, the lists are equal, and no batch is empty.
TEST(Server, BatchedStreamCarriesTheSameEventsInOrder) {
  Served s(sim_source(true));
  auto channel = grpc::CreateChannel(s.address, grpc::InsecureChannelCredentials());
  auto stub = v1::Events::NewStub(channel);
  v1::SubscribeRequest req;
  req.set_objects(true);
  req.set_initial_state(true);
  grpc::ClientContext plain_ctx, batched_ctx;
  auto plain = stub->Subscribe(&plain_ctx, req);
  auto batched = stub->SubscribeBatches(&batched_ctx, req);
  Client(s.options()).register_model_bytes("car", car_ply(), "ply");
  constexpr size_t kEvents = 40;
  std::vector<std::uint64_t> a, b;
  int empty_batches = 0;
  std::thread read_plain([&] {
    v1::Event e;
    while (a.size() < kEvents + 10 && plain->Read(&e)) a.push_back(e.sequence());
  });
  v1::EventBatch batch;
  while (b.size() < kEvents && batched->Read(&batch)) {
    empty_batches += batch.events_size() == 0;
    for (const v1::Event& e : batch.events()) b.push_back(e.sequence());
  }
  read_plain.join();
  plain_ctx.TryCancel();
  batched_ctx.TryCancel();
  ASSERT_GE(b.size(), kEvents);
  ASSERT_GE(a.size(), kEvents);
  EXPECT_EQ(empty_batches, 0);
  EXPECT_TRUE(std::is_sorted(b.begin(), b.end()) && std::adjacent_find(b.begin(), b.end()) == b.end()) << "increasing";
  const std::uint64_t lo = std::max(a.front(), b.front()), hi = std::min(a.back(), b.back());
  ASSERT_LT(lo, hi) << "the streams overlap";
  auto within = [&](const std::vector<std::uint64_t>& v) {
    std::vector<std::uint64_t> w;
    for (auto q : v)
      if (q >= lo && q <= hi) w.push_back(q);
    return w;
  };
  EXPECT_EQ(within(a), within(b));
  EXPECT_GE(within(b).size(), kEvents / 2);
}

// §9.3 over the API: a hand lifts the tracked box (scenarios/held_box.yaml, everything 1.5 s
// later), carries it and puts it down. ObjectMoved says `held` while it is in the air, at the
// simulator's height, and not after.
TEST(Server, ObjectEventsSayWhenAHandHoldsTheObject) {
  sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("held_box"));
  constexpr float kLater = 1.5f;
  sc.frames += static_cast<int>(kLater * sc.fps);
  sc.objects[0].path->start += kLater;
  sc.hands[0].carry_start += kLater;
  sc.hands[0].carry_end += kLater;
  sc.hands[1].touches[0].start += kLater;
  // Deterministic whatever the machine's load: the simulator is not paced in real time and the
  // runtime takes every frame in turn (lockstep: none skipped, so the carried box never jumps
  // further between two processed frames than the scenario moves it in one), and the model is
  // registered before the first frame.
  sensor::SimSourceConfig sc_cfg;
  sc_cfg.real_time = false;
  auto src = std::make_unique<sensor::SimSource>(sc, sc_cfg);
  const sim::Simulator& truth = src->simulator();
  ServerConfig cfg;
  cfg.lockstep = true;
  cfg.events.max_queue = 1 << 16;  // the client reads while frames come as fast as the pipeline goes: never dropped
  TriangleMesh box = sim::make_shape("box_10x6x3");
  const fs::path p = fs::temp_directory_path() / ("flowput_server_test_box_" + std::to_string(::getpid()) + ".ply");
  save_ply(p.string(), box);
  ModelRequest box_request;
  box_request.name = "box";
  box_request.mesh_data = read_bytes(p);
  box_request.format = "ply";
  fs::remove(p);
  Served s(std::move(src), cfg, {}, {}, [&](Runtime& rt) { rt.register_model(box_request); });
  Client client(s.options());
  auto stream = client.subscribe();
  Event e;
  int held_events = 0, lost = 0;
  float worst_m = 0, worst_deg = 0;
  bool put_down = false;
  float highest = 0;
  while (stream->next(e)) {
    lost += e.kind == EventKind::object_lost;
    const float z_true = truth.state_at(e.time_s).T_table_object[0].translation().z();
    if (e.object.held) {
      ++held_events;
      highest = std::max(highest, e.object.T_table_object.translation().z());
      // In the air the served pose is the simulator's within §8.2's 3 mm and 5° plus the margin
      // held_object_test gives a box carried in the air (1.5 mm, 1°: one frame's pose, seen
      // partly behind the hand, unsmoothed).
      // The box looks the same after a half turn about its vertical axis: the nearer of the two.
      const Pose T = truth.state_at(e.time_s).T_table_object[0];
      const Pose T_turned = T * Pose(Eigen::AngleAxisf(static_cast<float>(M_PI), Eigen::Vector3f::UnitZ()));
      const float dt = std::min(translation_distance(T, e.object.T_table_object), translation_distance(T_turned, e.object.T_table_object));
      const float dr = std::min(rotation_distance(T, e.object.T_table_object), rotation_distance(T_turned, e.object.T_table_object)) * 180.0f /
                       static_cast<float>(M_PI);
      worst_m = std::max(worst_m, dt), worst_deg = std::max(worst_deg, dr);
      EXPECT_LT(dt, 0.0045f) << "t " << e.time_s;
      EXPECT_LT(dr, 6.0f) << "t " << e.time_s;
    }
    if (held_events > 0 && !e.object.held && z_true == 0) {
      put_down = true;
      EXPECT_EQ(e.object.T_table_object.translation().z(), 0.0f) << "back on the table, snapped onto it";
      break;
    }
    if (e.time_s > sc.frames / sc.fps) break;
  }
  std::printf("held box served poses: worst %.2f mm, %.2f deg over %d held events\n", worst_m * 1e3f, worst_deg, held_events);
  EXPECT_EQ(lost, 0);
  EXPECT_GE(held_events, 5) << (stream->error() ? stream->error()->what() : "");
  EXPECT_GT(highest, 0.06f) << "lifted 7 cm";
  EXPECT_TRUE(put_down);
  EXPECT_EQ(s.rt->status().frames_skipped, 0) << "lockstep: every frame processed";
}

TEST(Server, SimulationApiDrivesTheObject) {
  Served s(sim_source(false));
  Client client(s.options());
  client.register_model_bytes("car", car_ply(), "ply");
  auto stream = client.subscribe(true);
  Event e;
  ASSERT_TRUE(stream->next(e));
  EXPECT_EQ(e.kind, EventKind::object_recognised);
  EXPECT_LT(translation_distance(e.object.T_table_object, planar_pose(0, 0.05f, 0, 0)), 0.005f);
  // 1.5 cm steps to x = 9 cm, y = 5 cm: within the tracker's 2 cm crop margin, so each is followed.
  Pose target;
  for (int k = 1; k <= 6; ++k) {
    target = planar_pose(0.015f * static_cast<float>(k), 0.05f, 0, 0.05f * static_cast<float>(k));
    client.set_object_pose("car", target);
    std::this_thread::sleep_for(flowput::test::wait_ms(100));
  }
  bool reached = false;
  while (!reached && stream->next(e)) {
    ASSERT_NE(e.kind, EventKind::object_lost);
    // 3 mm and 2°: the settled (smoothed) pose of a resting object (§8.2's criterion is 3 mm, 5°).
    reached = translation_distance(e.object.T_table_object, target) < 0.003f && rotation_distance(e.object.T_table_object, target) < 0.035f;
  }
  EXPECT_TRUE(reached);
  client.clear_overrides();
}

TEST(Server, BadMessagesAreRefusedWithAReasonAndLoseNothing) {
  ServerConfig cfg;
  cfg.models.max_mesh_bytes = 400000;
  Served s(sim_source(false), cfg);
  Client client(s.options());
  client.register_model_bytes("car", car_ply(), "ply");
  auto expect = [&](auto&& call, const std::string& code, const std::string& says) {
    try {
      call();
      ADD_FAILURE() << "accepted; expected " << code << " saying '" << says << "'";
    } catch (const ClientError& e) {
      EXPECT_EQ(e.code_name(), code) << e.what();
      EXPECT_NE(e.message().find(says), std::string::npos) << e.what();
    }
  };
  const std::string ply = car_ply();
  expect([&] { client.register_model_bytes("", ply, "ply"); }, "INVALID_ARGUMENT", "name");
  expect([&] { client.register_model_bytes("a b", ply, "ply"); }, "INVALID_ARGUMENT", "name may only");
  expect([&] { client.register_model_bytes("car", ply, "ply"); }, "ALREADY_EXISTS", "already registered");
  expect([&] { client.register_model_bytes("x", ply, "gltf"); }, "INVALID_ARGUMENT", "format");
  expect([&] { client.register_model_bytes("x", "ply\nformat ascii 1.0\nelement vertex 3\n", "ply"); }, "INVALID_ARGUMENT", "does not load");
  expect([&] { client.register_model_bytes("x", "solid x\nendsolid x\n", "stl"); }, "INVALID_ARGUMENT", "does not load");
  expect([&] { client.register_model_file("x", "/nonexistent/car.ply"); }, "INVALID_ARGUMENT", "/nonexistent/car.ply");
  expect([&] { client.register_model_bytes("x", ply, "ply", "mm"); }, "INVALID_ARGUMENT", "across");  // 0.14 mm
  expect([&] { client.register_model_bytes("x", car_ply(20), "ply"); }, "INVALID_ARGUMENT", "across");  // 2.9 m
  expect([&] { client.register_model_bytes("x", ply, "ply", "furlong"); }, "INVALID_ARGUMENT", "furlong");  // refused by the client library
  expect([&] { client.register_model_bytes("x", std::string(500000, 'a'), "ply"); }, "INVALID_ARGUMENT", "limit is 400000");
  const std::string nan_ply = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                              "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n0.1 0 0\nnan 0.1 0\n3 0 1 2\n";
  expect([&] { client.register_model_bytes("x", nan_ply, "ply"); }, "INVALID_ARGUMENT", "does not load");
  expect([&] { client.set_object_pose("bicycle", Pose::Identity()); }, "NOT_FOUND", "bicycle");
  expect([&] { client.set_object_pose("car", planar_pose(std::nanf(""), 0, 0, 0)); }, "INVALID_ARGUMENT", "NaN");
  expect([&] { client.set_object_pose("car", planar_pose(20, 0, 0, 0)); }, "INVALID_ARGUMENT", "10 m");
  sim::HandPose bad;
  bad.finger_dir = Eigen::Vector3f::Zero();
  expect([&] { client.set_hand_pose("right", bad); }, "INVALID_ARGUMENT", "finger_direction");
  expect([&] { client.set_hand_pose("left", std::nullopt); }, "NOT_FOUND", "left");

  // What the client library does not send: raw messages.
  auto channel = grpc::CreateChannel(s.address, grpc::InsecureChannelCredentials());
  {
    auto stub = v1::Models::NewStub(channel);
    grpc::ClientContext ctx;
    v1::RegisterModelRequest req;
    req.set_name("regions");
    req.set_mesh_data(ply);
    req.set_format("ply");
    req.add_regions()->set_name("roof");  // a region without triangles, samples, boxes or spheres
    v1::RegisterModelResponse resp;
    const grpc::Status st = stub->RegisterModel(&ctx, req, &resp);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(st.error_message().find("empty"), std::string::npos) << st.error_message();
  }
  {
    auto stub = v1::Models::NewStub(channel);
    grpc::ClientContext ctx;
    v1::RegisterModelRequest req;
    req.set_name("unit");
    req.set_mesh_data(ply);
    req.set_format("ply");
    req.set_unit(static_cast<v1::LengthUnit>(99));  // a unit from a newer proto
    v1::RegisterModelResponse resp;
    const grpc::Status st = stub->RegisterModel(&ctx, req, &resp);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(st.error_message().find("99"), std::string::npos) << st.error_message();
  }
  {
    auto stub = v1::Models::NewStub(channel);
    grpc::ClientContext ctx;
    v1::RegisterModelRequest req;
    req.set_name("none");
    v1::RegisterModelResponse resp;
    EXPECT_EQ(stub->RegisterModel(&ctx, req, &resp).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  {
    auto stub = v1::Simulation::NewStub(channel);
    grpc::ClientContext ctx;
    v1::SetObjectPoseRequest req;
    req.set_name("car");
    req.mutable_t_table_object()->mutable_rotation();  // all zero
    v1::SimState resp;
    const grpc::Status st = stub->SetObjectPose(&ctx, req, &resp);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(st.error_message().find("zero quaternion"), std::string::npos) << st.error_message();
  }
  {
    auto stub = v1::Events::NewStub(channel);
    grpc::ClientContext ctx;
    v1::SubscribeRequest req;  // neither objects nor touches
    auto reader = stub->Subscribe(&ctx, req);
    v1::Event ev;
    EXPECT_FALSE(reader->Read(&ev));
    EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  // Nothing registered was lost, and the server still serves.
  const auto models = client.list_models();
  ASSERT_EQ(models.size(), 1u);
  EXPECT_EQ(models[0].name, "car");
  EXPECT_EQ(client.not_served().size(), not_served_rpcs().size());
}

TEST(Server, TokenIsCheckedOnEveryCall) {
  GrpcServerConfig g;
  g.token = "s3cret";
  Served s(sim_source(false, false), {}, g);
  for (const std::string token : {"", "wrong", "s3cre"}) {
    Client c(s.options(token));
    try {
      c.list_models();
      ADD_FAILURE() << "token '" << token << "' let in";
    } catch (const ClientError& e) {
      EXPECT_EQ(e.code_name(), "UNAUTHENTICATED");
    }
    auto stream = c.subscribe();
    Event e;
    EXPECT_FALSE(stream->next(e));
    ASSERT_TRUE(stream->error());
    EXPECT_EQ(stream->error()->code_name(), "UNAUTHENTICATED");
  }
  Client ok(s.options("s3cret"));
  EXPECT_NO_THROW(ok.list_models());
  EXPECT_NO_THROW(ok.status());
  // Beyond loopback only with a token.
  EXPECT_TRUE(is_loopback("127.0.0.1:1"));
  EXPECT_TRUE(is_loopback("localhost:1"));
  EXPECT_TRUE(is_loopback("[::1]:1"));
  EXPECT_FALSE(is_loopback("0.0.0.0:1"));
  EXPECT_FALSE(is_loopback("192.168.1.4:1"));
  GrpcServerConfig open;
  open.listen = "0.0.0.0:0";
  EXPECT_THROW(GrpcServer(*s.rt, open), InputError);
}

// Twenty clients read as fast as they can; one stops reading. It is dropped with a status, the
// twenty get every event in order, and the publisher never waited for anyone.
TEST(Server, SlowClientIsDroppedOthersKeepEveryEventInOrder) {
  ServerConfig cfg;
  cfg.events.max_queue = 64;
  GrpcServerConfig g;
  g.cancel_dropped_after_s = 60;  // this test reads the slow client's status itself
  Served s(sim_source(false, true), cfg, g);  // no models: the frames make no events, the test publishes them
  constexpr int kClients = 20;
  std::vector<std::atomic<std::uint64_t>> received(kClients);
  std::vector<std::atomic<bool>> in_order(kClients);
  std::vector<std::thread> readers;
  std::atomic<bool> done{false};
  for (int c = 0; c < kClients; ++c) {
    in_order[c] = true;
    readers.emplace_back([&, c] {
      Client client(s.options());
      auto stream = client.subscribe();
      Event e;
      std::uint64_t expect = 1;
      while (!done && stream->next(e)) {
        if (e.sequence != expect) in_order[c] = false;
        expect = e.sequence + 1;
        received[c] = e.sequence;
      }
    });
  }
  // The slow client: subscribes on its own channel (small flow-control window) and never reads.
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 16384);
  auto slow_channel = grpc::CreateCustomChannel(s.address, grpc::InsecureChannelCredentials(), args);
  auto slow_stub = v1::Events::NewStub(slow_channel);
  grpc::ClientContext slow_ctx;
  v1::SubscribeRequest req;
  req.set_objects(true);
  auto slow = slow_stub->Subscribe(&slow_ctx, req);
  ASSERT_TRUE(eventually([&] { return s.rt->bus().subscribers() == kClients + 1; }, 10));

  // Events with a long model name (1 kB each) fill the slow client's buffers quickly. Publish in
  // batches and let the twenty catch up after each, until the slow one is dropped.
  std::vector<Event> batch(50);
  for (auto& e : batch) e.object.model_name = std::string(1000, 'x');
  std::uint64_t published = 0;
  int batches = 0;
  while (s.rt->bus().dropped() == 0 && batches < 2000) {
    s.rt->bus().publish(batch);
    published += batch.size();
    ++batches;
    ASSERT_TRUE(eventually(
        [&] {
          for (auto& r : received)
            if (r < published) return false;
          return true;
        },
        20))
        << "a fast client fell behind at " << published;
  }
  EXPECT_EQ(s.rt->bus().dropped(), 1u) << "after " << published << " events";
  EXPECT_EQ(s.rt->bus().subscribers(), static_cast<size_t>(kClients));
  // The slow client drains what reached it and then hears why it was dropped.
  v1::Event ev;
  std::uint64_t slow_got = 0;
  while (slow->Read(&ev)) ++slow_got;
  const grpc::Status st = slow->Finish();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << st.error_message();
  EXPECT_NE(st.error_message().find("did not keep up"), std::string::npos) << st.error_message();
  EXPECT_LT(slow_got, published);
  // The twenty keep receiving after the drop.
  s.rt->bus().publish(batch);
  published += batch.size();
  EXPECT_TRUE(eventually(
      [&] {
        for (auto& r : received)
          if (r < published) return false;
        return true;
      },
      20));
  for (int c = 0; c < kClients; ++c) EXPECT_TRUE(in_order[c]) << "client " << c;
  EXPECT_EQ(Client(s.options()).status().subscribers_dropped, 1u);
  done = true;
  s.rt->bus().publish(batch);
  for (auto& t : readers) t.join();
}

// Delivery holds no thread per subscriber (gRPC's callback API, docs/API.md "Threads"): twenty
// open streams add no twenty server threads, and each still gets what is published. (The sync
// API held one gRPC thread per stream, blocked in Write: +20 here.) The clients' streams are
// opened from this one thread, so the client side adds no thread per stream either.
TEST(Server, TwentyStreamsHoldNoThreadEach) {
  Served s(sim_source(false, true));
  const auto threads = [] { return std::distance(fs::directory_iterator("/proc/self/task"), fs::directory_iterator()); };
  Client client(s.options());
  auto warm = client.subscribe();  // the first stream starts what gRPC starts once
  ASSERT_TRUE(eventually([&] { return s.rt->bus().subscribers() == 1; }, 10));
  Event e;
  e.kind = EventKind::object_moved;
  s.rt->bus().publish({e});
  ASSERT_TRUE(warm->next(e));
  const auto before = threads();
  constexpr int kStreams = 20;
  std::vector<std::unique_ptr<EventStream>> streams;
  for (int k = 0; k < kStreams; ++k) streams.push_back(client.subscribe());
  ASSERT_TRUE(eventually([&] { return s.rt->bus().subscribers() == kStreams + 1; }, 10));
  for (int round = 0; round < 3; ++round) {
    s.rt->bus().publish({e});
    for (auto& st : streams) ASSERT_TRUE(st->next(e));
  }
  const auto after = threads();
  // A few threads may come and go in gRPC's own pools; one per stream would be +20.
  EXPECT_LT(after - before, kStreams / 2) << before << " threads before the twenty streams, " << after << " with them";
}

// The callback client (Client::subscribe_callback, a ClientReadReactor) hears what the blocking
// one hears: side by side while the car drives, over the sequence numbers both saw, the same
// events in the same order; cancel() ends it with CANCELLED and the handler is not called after
// the stream is destroyed; a handler that throws ends its stream with the exception's text.
TEST(Server, CallbackStreamCarriesTheBlockingStreamsEvents) {
  Served s(sim_source(true));
  Client client(s.options());
  auto blocking = client.subscribe(true);
  std::mutex m;
  std::vector<std::uint64_t> cb;
  std::atomic<int> calls_after{0};
  std::atomic<bool> destroyed{false};
  auto stream = client.subscribe_callback(
      [&](const Event& e) {
        if (destroyed) ++calls_after;
        std::lock_guard lock(m);
        cb.push_back(e.sequence);
      },
      true);
  auto thrower = client.subscribe_callback([](const Event&) { throw std::runtime_error("the app's widget broke"); }, true);
  client.register_model_bytes("car", car_ply(), "ply");
  constexpr size_t kEvents = 40;
  std::vector<std::uint64_t> bl;
  Event e;
  while (bl.size() < kEvents && blocking->next(e)) bl.push_back(e.sequence);
  ASSERT_TRUE(eventually([&] { std::lock_guard lock(m); return !cb.empty() && cb.back() >= bl.back(); }, 10));
  stream->cancel();
  ASSERT_TRUE(stream->wait(5000ms)) << "cancel ends the stream";
  ASSERT_TRUE(stream->error());
  EXPECT_EQ(stream->error()->code_name(), "CANCELLED");
  stream.reset();
  destroyed = true;
  ASSERT_TRUE(thrower->wait(5000ms)) << "a throwing handler ends its stream";
  ASSERT_TRUE(thrower->error());
  EXPECT_EQ(thrower->error()->code_name(), "UNKNOWN");
  EXPECT_NE(thrower->error()->message().find("the app's widget broke"), std::string::npos) << thrower->error()->what();
  std::this_thread::sleep_for(flowput::test::wait_ms(100));
  EXPECT_EQ(calls_after, 0);
  std::lock_guard lock(m);
  EXPECT_TRUE(std::is_sorted(cb.begin(), cb.end()) && std::adjacent_find(cb.begin(), cb.end()) == cb.end()) << "increasing";
  const std::uint64_t hi = bl.back();
  std::vector<std::uint64_t> cb_upto;
  for (auto q : cb)
    if (q >= bl.front() && q <= hi) cb_upto.push_back(q);
  EXPECT_EQ(cb_upto, bl) << "the same events as the blocking stream, in order";
  EXPECT_THROW(client.subscribe_callback({}), ClientError) << "an empty handler";
}

// Niceness is per thread (Linux) and only ever raised; out of range is refused with the reason.
TEST(ThreadPriority, NicenessIsPerThreadAndOnlyRaised) {
  const int main_nice = this_thread_nice();
  int set = -1, after_lower = -1;
  std::string bad;
  std::thread t([&] {
    EXPECT_EQ(set_this_thread_nice(std::min(19, main_nice + 7)), "");
    set = this_thread_nice();
    EXPECT_EQ(set_this_thread_nice(main_nice), "") << "asking for less is no error";
    after_lower = this_thread_nice();
    bad = set_this_thread_nice(25);
  });
  t.join();
  EXPECT_EQ(set, std::min(19, main_nice + 7));
  EXPECT_EQ(after_lower, set) << "never raised back";
  EXPECT_NE(bad.find("outside 0..19"), std::string::npos) << bad;
  EXPECT_EQ(this_thread_nice(), main_nice) << "the other threads keep theirs";
}

// The background thread (projectability, layout) and the simulator's capture thread run at
// their configured niceness, every other thread of the server as it started: counted over
// /proc/self/task (field 19 of each thread's stat is its nice value).
TEST(Server, BackgroundAndSimulatorThreadsYieldTheCores) {
  const auto nice_of_threads = [] {
    std::map<int, int> count;
    for (const auto& d : fs::directory_iterator("/proc/self/task")) {
      std::ifstream in(d.path() / "stat");
      std::string stat((std::istreambuf_iterator<char>(in)), {});
      const size_t close = stat.rfind(')');  // the name may hold spaces; fields from state on follow
      if (close == std::string::npos) continue;
      std::istringstream rest(stat.substr(close + 2));
      std::string field;
      for (int k = 3; k <= 19 && rest >> field; ++k)
        if (k == 19) ++count[std::stoi(field)];
    }
    return count;
  };
  const int base = this_thread_nice();
  ServerConfig cfg;
  cfg.background.nice = std::min(19, base + 6);
  cfg.sim_capture_nice = std::min(19, base + 9);
  Served s(sim_source(false), cfg);
  ASSERT_TRUE(eventually([&] { return s.rt->status().frames_processed > 2; }, 20));
  const std::map<int, int> n = nice_of_threads();
  const auto at = [&](int v) { return n.count(v) ? n.at(v) : 0; };
  // At least one each (a thread either of them starts inherits its niceness: OpenCV's pool, if it makes one there).
  if (base + 9 <= 19) {
    EXPECT_GE(at(base + 6), 1) << "the background thread";
    EXPECT_GE(at(base + 9), 1) << "the capture thread";
  }
  EXPECT_GE(at(base), 2) << "the frame thread and this one, at least, as they were";
}

// A client process killed with SIGKILL mid-stream: the server notices, forgets it, serves on.
TEST(Server, ClientKilledMidStream) {
  Served s(sim_source(false, true));
  const std::string port = s.address.substr(s.address.rfind(':') + 1);
  const std::string address = "127.0.0.1:" + port;
  std::vector<std::string> argv_s = {FLOWPUT_CLIENT_EXAMPLE, "--address", address, "--events", "0"};
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ), 0);
  ASSERT_TRUE(eventually([&] { return s.rt->bus().subscribers() == 1; }, 20)) << "the example never subscribed";
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status));
  EXPECT_TRUE(eventually([&] { return s.rt->bus().subscribers() == 0; }, 10)) << "the dead client's stream is still open";
  Client client(s.options());
  auto stream = client.subscribe();
  ASSERT_TRUE(eventually([&] { return s.rt->bus().subscribers() == 1; }, 10));
  Event e;
  e.kind = EventKind::object_moved;
  s.rt->bus().publish({e});
  ASSERT_TRUE(stream->next(e));
  EXPECT_GT(e.sequence, 0u);
}

// A recording that ends: status says so, the tracked car is kept, RestartSource plays it again
// with the same object id and pipeline time still increasing. Played at its recorded 30 Hz in
// lockstep (ServerConfig::lockstep): the pipeline takes every frame in turn, so what is asserted
// holds after the same frames whatever the pipeline's speed (under the sanitizers it runs at
// about 2 frames/s, and a replay that skips frames would end before the car is recognised).
TEST(Server, ReplayEndsAndRestarts) {
  const fs::path dir = fs::temp_directory_path() / ("flowput_server_replay_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  {
    // 45 frames (1.5 s at 30 Hz): under load the frame thread may see its first frame before the
    // model from the state file reaches it, and a rejected cluster is retried 0.5 s later; 12
    // frames (0.4 s) left no room for that retry and made the test flaky on a busy CI machine.
    const sim::Simulator sim(car_scenario(false, 45));
    BopSceneWriter w(dir, sim.scene_info());
    for (int k = 0; k < 45; ++k) w.write(sim.frame(k));
    w.finish();
  }
  sensor::ReplaySourceConfig rc;
  rc.real_time = true;
  // The model comes from the state file, so it is there from the first frame.
  const fs::path state = dir.string() + ".state.json";
  {
    ModelRegistry reg(state);
    ModelRequest r;
    r.name = "car";
    r.mesh_data = car_ply();
    r.format = "ply";
    reg.add(r);
  }
  ServerConfig cfg;
  cfg.lockstep = true;
  Served s(std::make_unique<sensor::ReplaySource>(dir, rc), cfg, {}, state);
  Client client(s.options());
  auto stream = client.subscribe();
  ASSERT_TRUE(eventually([&] { return client.status().source.status.state == sensor::SourceState::ended; }, 20));
  RuntimeStatus st = client.status();
  EXPECT_NE(st.source.status.reason.find("ended"), std::string::npos);
  EXPECT_EQ(st.frames_skipped, 0) << "lockstep: every recorded frame reaches the pipeline";
  ASSERT_EQ(st.objects.size(), 1u) << "the car stays tracked while the source is over";
  const int id = st.objects[0].object_id;
  const std::int64_t frames = st.frames_processed;
  EXPECT_NO_THROW(client.list_models());  // still serving
  client.restart_source();
  ASSERT_TRUE(eventually([&] { return client.status().frames_processed > frames + 5; }, 20));
  ASSERT_TRUE(eventually([&] { return client.status().source.status.state == sensor::SourceState::ended; }, 20));
  st = client.status();
  ASSERT_EQ(st.objects.size(), 1u);
  EXPECT_EQ(st.objects[0].object_id, id);
  EXPECT_EQ(st.frames_skipped, 0);
  s.rt->bus().close_all("test over");
  Event e;
  double last_t = -1;
  int recognised = 0;
  while (stream->next(e)) {
    EXPECT_GT(e.time_s, last_t);
    last_t = e.time_s;
    recognised += e.kind == EventKind::object_recognised;
    EXPECT_NE(e.kind, EventKind::object_lost);
  }
  EXPECT_EQ(recognised, 1) << "recognised once; after the restart it is the same tracked car";
  fs::remove_all(dir);
  fs::remove_all(state.string() + ".models");
  fs::remove(state);
}

// Models survive a restart of the server through the state file; a broken state file is an error
// naming it, not a silent empty start.
TEST(Server, StateFileKeepsModels) {
  const fs::path state = fs::temp_directory_path() / ("flowput_server_state_" + std::to_string(::getpid()) + ".json");
  fs::remove(state);
  int id = 0;
  {
    Served s(sim_source(false, false), {}, {}, state);
    id = Client(s.options()).register_model_bytes("car", car_ply(), "ply").id;
  }
  {
    Served s(sim_source(false, true), {}, {}, state);
    Client client(s.options());
    const auto models = client.list_models();
    ASSERT_EQ(models.size(), 1u);
    EXPECT_EQ(models[0].id, id);
    EXPECT_EQ(models[0].name, "car");
    // And perception has it: the static car is recognised without registering again.
    auto stream = client.subscribe(true);
    Event e;
    ASSERT_TRUE(stream->next(e));
    EXPECT_EQ(e.object.model_name, "car");
  }
  std::ofstream(state) << "{\"format_version\": 1, \"models\": [{\"id\": 1}]}";
  try {
    ModelRegistry broken(state);
    ADD_FAILURE() << "a broken state file was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(state.string()), std::string::npos) << e.what();
  }
  // Numbers that are not what they must be, each refused naming the file and the value (found by
  // fuzz_state_file: a format_version beyond int was undefined behaviour in get<int>()).
  for (const auto& [text, says] : std::vector<std::pair<std::string, std::string>>{
           {R"({"format_version": 1666666666666666666666666, "models": []})", "format_version 1.666666666666666"},
           {R"({"format_version": 1.5, "models": []})", "format_version 1.5"},
           {R"({"format_version": 1, "models": [], "viewers": [{"name": "s", "eye": [0, 1e300, 1], "hand": "right"}]})", "eye must be [x, y, z] in metres"}}) {
    std::ofstream(state) << text;
    try {
      ModelRegistry broken(state);
      ADD_FAILURE() << "read: " << text;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
  }
  fs::remove_all(state.string() + ".models");
  fs::remove(state);
}

namespace {
// A source whose frames stop and come back (a camera unplugged and plugged in again).
class GatedSource final : public sensor::FrameSource {
 public:
  explicit GatedSource(std::unique_ptr<sensor::SimSource> s) : inner_(std::move(s)) {}
  bool next(sensor::SensorFrame& out) override {
    if (paused) {
      std::this_thread::sleep_for(10ms);
      return false;
    }
    return inner_->next(out);
  }
  void restart() override { inner_->restart(); }
  sensor::SourceStatus status() const override { return inner_->status(); }
  std::string describe() const override { return "gated:" + inner_->describe(); }
  double frame_rate_hz() const override { return inner_->frame_rate_hz(); }
  std::atomic<bool> paused{false};

 private:
  std::unique_ptr<sensor::SimSource> inner_;
};
}  // namespace

TEST(Server, FramesStopAndComeBack) {
  auto gated = std::make_unique<GatedSource>(sim_source(false, true));
  GatedSource* gate = gated.get();
  ServerConfig cfg;
  cfg.stall_after_s = 0.3;
  Served s(std::move(gated), cfg);
  Client client(s.options());
  client.register_model_bytes("car", car_ply(), "ply");
  ASSERT_TRUE(eventually([&] { return client.status().objects.size() == 1; }, 20));
  gate->paused = true;
  ASSERT_TRUE(eventually([&] { return client.status().source.stalled; }, 10));
  // The rate counts the frames of the last second: it falls to 0 a second after the last one.
  EXPECT_TRUE(eventually([&] { return client.status().frame_rate_hz == 0; }, 5));
  RuntimeStatus st = client.status();
  EXPECT_TRUE(st.source.stalled);
  EXPECT_EQ(st.objects.size(), 1u) << "tracked state is kept while frames are away";
  const std::int64_t frames = st.frames_processed;
  EXPECT_NO_THROW(client.list_models());
  gate->paused = false;
  ASSERT_TRUE(eventually([&] { return client.status().frames_processed > frames + 3; }, 10));
  st = client.status();
  EXPECT_FALSE(st.source.stalled);
  EXPECT_EQ(st.objects.size(), 1u);
}

#ifdef FLOWPUT_PYTHON3
// The Python client, generated from the same proto, against the real server: it registers the
// car by path and prints its recognition.
TEST(Server, PythonClientExample) {
  Served s(sim_source(false, true));
  const fs::path ply = fs::temp_directory_path() / ("flowput_server_py_car_" + std::to_string(::getpid()) + ".ply");
  std::ofstream(ply, std::ios::binary) << car_ply();
  const fs::path out = ply.string() + ".out";
  const std::string cmd = std::string(FLOWPUT_PYTHON3) + " " + FLOWPUT_PYTHON_DIR + "/client_example.py --address " + s.address +
                          " --model car=" + ply.string() + " --events 1 > " + out.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  const std::string text = read_bytes(out);
  EXPECT_EQ(rc, 0) << text;
  EXPECT_NE(text.find("registered model 1 'car'"), std::string::npos) << text;
  EXPECT_NE(text.find("object_recognised"), std::string::npos) << text;
  EXPECT_NE(text.find("(car)"), std::string::npos) << text;
  fs::remove(ply);
  fs::remove(out);
}
#endif
