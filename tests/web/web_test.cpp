// The web endpoint end to end: a server on the simulated table, a Beast client on its socket,
// checked against the simulator's truth and against the gRPC API the endpoint reuses.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include <google/protobuf/util/json_util.h>
#include <grpcpp/grpcpp.h>

#include "core/error.hpp"
#include "io/bop_scene.hpp"
#include "flowput/v1/elements.grpc.pb.h"
#include "server/client.hpp"
#include "web_fixture.hpp"

using namespace flowput;
using namespace flowput::test;
namespace v1 = ::flowput::v1;

namespace {

std::uint64_t seq(const json& e) { return std::stoull(e.at("sequence").get<std::string>()); }

// The simulator's pose of `name` through the socket's own Simulation/GetSimState.
json sim_translation(JsonSocket& s, const std::string& name) {
  const json r = s.call("Simulation/GetSimState", json::object());
  for (const json& o : r.at("response").at("objects"))
    if (o.at("name") == name) return o.at("T_table_object").at("translation");
  throw std::runtime_error("no object " + name);
}

// The hand's fingertip on a table point from the south, 50° down (the simulator's finger: its
// centre 8 mm above the surface), as tests/apps/apps_test.py presses.
json press(double x, double y) {
  const double sx = x + 0.05, sy = -0.85, down = 50 * M_PI / 180;
  const double hx = x - sx, hy = y - sy, n = std::hypot(hx, hy);
  return {{"name", "right"},
          {"present", true},
          {"fingertip", {{"x", x}, {"y", y}, {"z", 0.008}}},
          {"finger_direction", {{"x", hx / n * std::cos(down)}, {"y", hy / n * std::cos(down)}, {"z", -std::sin(down)}}},
          {"shoulder", {{"x", sx}, {"y", sy}, {"z", 0.30}}}};
}

json register_car(JsonSocket& s) {
  return s.call("Models/RegisterModel", {{"name", "car"}, {"mesh_path", toy_car_ply_path()}, {"unit", "METRE"}});
}

std::string error_code(const json& reply) { return reply.contains("error") ? reply["error"].value("code", "") : std::string("(no error)"); }

}  // namespace

// Events arrive as JSON with the bus's sequence numbers: the same numbers, kinds and order the
// gRPC stream gives at the same time; the recognised car is where the simulator put it; a touch
// made through the socket's Simulation calls comes down and up.
TEST(Web, EventsAreTheBusEventsAsJsonInTheGrpcStreamsOrder) {
  for (const auto& [x, y, yaw] : {std::tuple{0.0, 0.05, 0.0}, std::tuple{-0.2, -0.1, 70.0}}) {
    WebServed served({}, "", x, y, yaw);
    JsonSocket s(served.port());
    server::Client grpc_client(server::ClientOptions{served.grpc->address(), {}, 30});
    auto grpc_stream = grpc_client.subscribe(false, true, true);
    ASSERT_EQ(error_code(s.send_and_reply({{"subscribe", {{"objects", true}, {"touches", true}}}})), "(no error)");
    const json reg = register_car(s);
    ASSERT_TRUE(reg.contains("response")) << reg.dump();
    EXPECT_EQ(reg["response"]["model"]["name"], "car");

    ASSERT_TRUE(s.wait_event([](const json& e) { return e.contains("object_recognised"); }, 60)) << "no recognition";
    const json truth = sim_translation(s, "car");
    json got;
    for (const json& e : s.events)
      if (e.contains("object_recognised")) got = e["object_recognised"]["object"];
    EXPECT_EQ(got["model_name"], "car");
    // Recognition and tracking hold 3 mm (docs/PERCEPTION.md); 1 cm leaves room for the first frame's fit.
    EXPECT_NEAR(got["T_table_object"]["translation"]["x"].get<double>(), truth["x"].get<double>(), 0.01);
    EXPECT_NEAR(got["T_table_object"]["translation"]["y"].get<double>(), truth["y"].get<double>(), 0.01);
    EXPECT_NEAR(truth["x"].get<double>(), x, 1e-6);

    ASSERT_TRUE(s.call("Simulation/SetHandPose", press(0.25, -0.15)).contains("response"));
    ASSERT_TRUE(s.wait_event([](const json& e) { return e.contains("touch") && e["touch"]["phase"] == "DOWN"; }, 30)) << "no touch down";
    ASSERT_TRUE(s.call("Simulation/SetHandPose", {{"name", "right"}, {"present", false}}).contains("response"));
    ASSERT_TRUE(s.wait_event([](const json& e) { return e.contains("touch") && e["touch"]["phase"] == "UP"; }, 30)) << "no touch up";
    json down;
    for (const json& e : s.events)
      if (e.contains("touch") && e["touch"]["phase"] == "DOWN") down = e["touch"];
    // The touch smoother and the contact's centre: within 2 cm of the pressed point (docs/TOUCH.md).
    EXPECT_NEAR(down["point_table"]["x"].get<double>(), 0.25, 0.02);
    EXPECT_NEAR(down["point_table"]["y"].get<double>(), -0.15, 0.02);

    // Increasing sequence numbers, and the gRPC stream's events over the same range.
    for (size_t i = 1; i < s.events.size(); ++i) EXPECT_GT(seq(s.events[i]), seq(s.events[i - 1]));
    const std::uint64_t first = seq(s.events.front()), last = seq(s.events.back());
    std::vector<std::pair<std::uint64_t, std::string>> from_grpc, from_ws;
    for (const json& e : s.events) {
      const std::string kind = e.contains("touch") ? "touch" : e.contains("object_recognised") ? "object_recognised" : e.contains("object_moved") ? "object_moved" : "object_lost";
      from_ws.emplace_back(seq(e), kind);
    }
    server::Event ge;
    while (grpc_stream->next(ge)) {
      if (ge.sequence >= first && ge.sequence <= last) from_grpc.emplace_back(ge.sequence, ge.kind == server::EventKind::touch ? "touch" : server::to_string(ge.kind));
      if (ge.sequence >= last) break;
    }
    EXPECT_EQ(from_ws, from_grpc);
  }
}

// An element put through JSON is laid out by the server's background thread: its ElementLayout
// event says where, and gRPC's GetLayout says the same.
TEST(Web, PutElementThroughJsonAppearsInTheLayoutEvents) {
  WebServed served;
  JsonSocket s(served.port());
  ASSERT_EQ(error_code(s.send_and_reply({{"subscribe", {{"layout", true}, {"objects", true}}}})), "(no error)");
  cv::Mat3b img(40, 60, cv::Vec3b(0, 200, 255));
  std::vector<std::uint8_t> png;
  cv::imencode(".png", img, png);
  for (const auto& [id, ax, ay] : {std::tuple{"note-a", 0.3, 0.2}, std::tuple{"note-b", -0.35, -0.1}}) {
    const json put = s.call("Elements/PutElement", {{"element", {{"element_id", id},
                                                                 {"content", {{"encoding", "PNG"}, {"data", base64(std::string(png.begin(), png.end()))}}},
                                                                 {"size", {{"x", 0.09}, {"y", 0.06}}},
                                                                 {"anchor", {{"table_point", {{"x", ax}, {"y", ay}, {"z", 0}}}}}}}});
    ASSERT_TRUE(put.contains("response")) << put.dump();
    EXPECT_EQ(put["response"]["placement"]["element_id"], id);
    json placed;
    ASSERT_TRUE(s.wait_event(
        [&, id = std::string(id)](const json& e) {
          if (!e.contains("element_layout") || e["element_layout"]["element_id"] != id || !e["element_layout"]["visible"].get<bool>()) return false;
          placed = e["element_layout"];
          return true;
        },
        30))
        << "no layout event for " << id;
    // The layout keeps an element near its anchor on free table (weight_distance 1): within its 10 cm size.
    EXPECT_NEAR(placed["centre_table"]["x"].get<double>(), ax, 0.1);
    EXPECT_NEAR(placed["centre_table"]["y"].get<double>(), ay, 0.1);
    // GetLayout (the gRPC service's answer) agrees with the last event of an update up to its
    // own: no event since means the element moved less than the events' 1 mm threshold.
    const json layout = s.call("Elements/GetLayout", json::object());
    s.next_other(0.3);  // events of that update still on their way
    json p;
    for (const json& q : layout["response"]["placements"])
      if (q["element_id"] == id) p = q;
    ASSERT_FALSE(p.is_null());
    const std::uint64_t upto = std::stoull(p["layout_update"].get<std::string>());
    json last;
    for (const json& ev : s.events)
      if (ev.contains("element_layout") && ev["element_layout"]["element_id"] == id &&
          std::stoull(ev["element_layout"]["layout_update"].get<std::string>()) <= upto)
        last = ev["element_layout"];
    EXPECT_TRUE(p["visible"].get<bool>());
    EXPECT_NEAR(p["centre_table"]["x"].get<double>(), last["centre_table"]["x"].get<double>(), 0.0011);
    EXPECT_NEAR(p["centre_table"]["y"].get<double>(), last["centre_table"]["y"].get<double>(), 0.0011);
  }
}

// Malformed JSON, an oversized message, unknown messages and calls, a binary message, a request
// the service refuses: each gets an error naming what, and the socket and the server keep serving.
TEST(Web, BadMessagesGetAnErrorAndTheServerKeepsServing) {
  web::WebServerConfig cfg;
  cfg.max_message_bytes = 4096;
  WebServed served(cfg);
  JsonSocket s(served.port());
  EXPECT_EQ(s.hello["hello"]["max_message_bytes"], 4096);

  s.send_raw("{\"call\": \"Status/GetStatus\", ");
  json e = s.next_other(10);
  EXPECT_EQ(error_code(e), "INVALID_ARGUMENT");
  EXPECT_NE(e["error"]["message"].get<std::string>().find("malformed JSON"), std::string::npos) << e.dump();

  s.send_raw(std::string(10000, ' ') + "{}");
  e = s.next_other(10);
  EXPECT_EQ(error_code(e), "RESOURCE_EXHAUSTED");
  EXPECT_NE(e["error"]["message"].get<std::string>().find("10002 bytes, over the limit of 4096"), std::string::npos) << e.dump();

  e = s.send_and_reply({{"launch", "rockets"}});
  EXPECT_EQ(error_code(e), "INVALID_ARGUMENT");
  EXPECT_NE(e["error"]["message"].get<std::string>().find("unknown message key 'launch'"), std::string::npos) << e.dump();

  e = s.call("Elements/Explode", json::object());
  EXPECT_EQ(error_code(e), "UNIMPLEMENTED");
  EXPECT_NE(e["error"]["message"].get<std::string>().find("Elements/PutElement"), std::string::npos) << "the calls are listed: " << e.dump();

  e = s.call("Events/Subscribe", json::object());
  EXPECT_EQ(error_code(e), "UNIMPLEMENTED");

  e = s.call("Elements/GetLayout", {{"no_such_field", 1}});
  EXPECT_EQ(error_code(e), "INVALID_ARGUMENT");
  EXPECT_NE(e["error"]["message"].get<std::string>().find("no_such_field"), std::string::npos) << e.dump();

  s.send_raw("\x01\x02\x03", true);
  e = s.next_other(10);
  EXPECT_EQ(error_code(e), "INVALID_ARGUMENT");
  EXPECT_NE(e["error"]["message"].get<std::string>().find("binary"), std::string::npos) << e.dump();

  // The service's own check, word for word as a gRPC client gets it.
  e = s.call("Elements/PutElement", {{"element", {{"element_id", "x"}}}});
  EXPECT_EQ(error_code(e), "INVALID_ARGUMENT");
  {
    // The same request through gRPC's own stub.
    v1::PutElementRequest req;
    ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(R"({"element": {"element_id": "x"}})", &req).ok());
    auto stub = v1::Elements::NewStub(grpc::CreateChannel(served.grpc->address(), grpc::InsecureChannelCredentials()));
    grpc::ClientContext ctx;
    v1::ElementResponse resp;
    const grpc::Status st = stub->PutElement(&ctx, req, &resp);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_EQ(st.error_message(), e["error"]["message"].get<std::string>());
  }

  // Still serving: this socket, and a new one.
  EXPECT_TRUE(s.call("Status/GetStatus", json::object()).contains("response"));
  JsonSocket s2(served.port());
  EXPECT_TRUE(s2.call("Models/ListModels", json::object()).contains("response"));
}

// A page from another origin is refused at the handshake; the server's own origin is not; a Host
// that is not this machine (DNS rebinding) gets nothing either.
TEST(Web, APageFromAnotherOriginIsRefused) {
  WebServed served;
  const int port = served.port();
  try {
    WsClient ws("127.0.0.1", port, "/ws", {{"Origin", "http://evil.example"}});
    FAIL() << "a socket from http://evil.example was accepted";
  } catch (const HandshakeRefused& e) {
    EXPECT_EQ(e.status, 403);
  }
  const std::string own = "http://127.0.0.1:" + std::to_string(port);
  EXPECT_NO_THROW(JsonSocket(port, {{"Origin", own}}));
  EXPECT_NO_THROW(JsonSocket(port, {{"Origin", "http://localhost:" + std::to_string(port)}, {"Host", "localhost:" + std::to_string(port)}}));

  EXPECT_EQ(http_get("127.0.0.1", port, "/").status, 200);
  EXPECT_EQ(http_get("127.0.0.1", port, "/", {{"Host", "evil.example:" + std::to_string(port)}}).status, 403);
  EXPECT_EQ(http_get("127.0.0.1", port, "/", {{"Origin", "http://evil.example"}}).status, 403);
  EXPECT_EQ(http_get("127.0.0.1", port, "/../CMakeLists.txt").status, 400);
  EXPECT_EQ(http_get("127.0.0.1", port, "/no_such_file.js").status, 404);
}

// Beyond loopback without a token nothing is served (the endpoint refuses to start); with one,
// nothing is served without it, and with it (header, cookie or ?token=) everything is, calls too
// (the token is what the gRPC services check as well).
TEST(Web, OffLoopbackWithoutTheTokenNothingIsServed) {
  {
    WebServed loop;
    web::WebServerConfig open;
    open.listen = "0.0.0.0:0";
    try {
      web::WebServer w(*loop.rt, *loop.grpc, open);
      FAIL() << "served on 0.0.0.0 without a token";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("token"), std::string::npos) << e.what();
    }
  }
  web::WebServerConfig cfg;
  cfg.listen = "0.0.0.0:0";
  WebServed served(cfg, "s3cret-token");
  const int port = served.port();
  EXPECT_EQ(http_get("127.0.0.1", port, "/").status, 401);
  EXPECT_EQ(http_get("127.0.0.1", port, "/flowput.js").status, 401);
  EXPECT_EQ(http_get("127.0.0.1", port, "/?token=wrong").status, 401);
  try {
    WsClient ws("127.0.0.1", port, "/ws");
    FAIL() << "a socket without the token was accepted";
  } catch (const HandshakeRefused& e) {
    EXPECT_EQ(e.status, 401);
  }
  const HttpResult page = http_get("127.0.0.1", port, "/?token=s3cret-token");
  EXPECT_EQ(page.status, 200);
  EXPECT_NE(page.headers.at("set-cookie").find("flowput_token=s3cret-token"), std::string::npos);
  EXPECT_EQ(http_get("127.0.0.1", port, "/", {{"Cookie", "flowput_token=s3cret-token"}}).status, 200);
  JsonSocket s(port, {{"Authorization", "Bearer s3cret-token"}});
  EXPECT_TRUE(s.call("Status/GetStatus", json::object()).contains("response"));
  JsonSocket c(port, {{"Cookie", "flowput_token=s3cret-token"}});
  EXPECT_TRUE(c.call("Models/ListModels", json::object()).contains("response"));
}

// Images on request: binary messages with a header; the depth image is the camera's, and the car
// stands out of the table where the header's camera and pose project the simulator's car.
TEST(Web, FramesComeAsBinaryDepthColourAndIrWithTheirCamera) {
  WebServed served({}, "", 0.1, -0.05, 30);
  JsonSocket s(served.port());
  ASSERT_EQ(error_code(s.send_and_reply({{"frames", {{"depth", true}, {"color", true}, {"ir", true}, {"rate_hz", 5}}}})), "(no error)");
  std::map<std::string, WsMessage> got;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (got.size() < 3 && std::chrono::steady_clock::now() < until) {
    s.next_other(0.2);
    for (const WsMessage& m : s.binaries) {
      const std::uint32_t n = static_cast<std::uint8_t>(m.data[0]) | static_cast<std::uint8_t>(m.data[1]) << 8 | static_cast<std::uint8_t>(m.data[2]) << 16 |
                              static_cast<std::uint32_t>(static_cast<std::uint8_t>(m.data[3])) << 24;
      got[json::parse(m.data.substr(4, n))["type"].get<std::string>()] = m;
    }
    s.binaries.clear();
  }
  ASSERT_EQ(got.size(), 3u) << "no depth, colour and IR frames";
  const WsMessage& d = got["depth"];
  const std::uint32_t n = static_cast<std::uint8_t>(d.data[0]) | static_cast<std::uint8_t>(d.data[1]) << 8;
  const json h = json::parse(d.data.substr(4, n));
  const int w = h["width"], ht = h["height"];
  ASSERT_EQ(d.data.size(), 4 + n + static_cast<size_t>(w * ht * 2));
  EXPECT_EQ(h["camera"]["width"], w);
  auto depth_mm = [&](int u, int v) {
    const size_t i = 4 + n + 2 * (static_cast<size_t>(v) * w + u);
    return static_cast<int>(static_cast<std::uint8_t>(d.data[i]) | static_cast<std::uint8_t>(d.data[i + 1]) << 8);
  };
  // Project a table point with the header's T_camera_table and pinhole (distortion is small at the centre).
  auto project = [&](double x, double y, double z) {
    const auto& T = h["T_camera_table"];
    const double cx = T[0].get<double>() * x + T[1].get<double>() * y + T[2].get<double>() * z + T[3].get<double>();
    const double cy = T[4].get<double>() * x + T[5].get<double>() * y + T[6].get<double>() * z + T[7].get<double>();
    const double cz = T[8].get<double>() * x + T[9].get<double>() * y + T[10].get<double>() * z + T[11].get<double>();
    return std::tuple{h["camera"]["fx"].get<double>() * cx / cz + h["camera"]["cx"].get<double>(), h["camera"]["fy"].get<double>() * cy / cz + h["camera"]["cy"].get<double>(), cz};
  };
  const auto [cu, cv_, cz] = project(0.1, -0.05, 0.0);
  const auto [tu, tv, tz] = project(-0.4, 0.3, 0.0);
  // The car's top stands about 3 cm above the table (sim/shapes toy_car): nearer than the table by > 1 cm.
  EXPECT_LT(depth_mm(static_cast<int>(cu), static_cast<int>(cv_)), cz * 1000 - 10);
  // A bare table point: its depth within 1 cm of the projected one (ToF noise ~1 mm at 1 m).
  EXPECT_NEAR(depth_mm(static_cast<int>(tu), static_cast<int>(tv)), tz * 1000, 10);
  const WsMessage& c = got["color"];
  const std::uint32_t cn = static_cast<std::uint8_t>(c.data[0]) | static_cast<std::uint8_t>(c.data[1]) << 8;
  const std::string jpg = c.data.substr(4 + cn);
  const cv::Mat img = cv::imdecode(std::vector<std::uint8_t>(jpg.begin(), jpg.end()), cv::IMREAD_COLOR);
  EXPECT_EQ(img.cols, json::parse(c.data.substr(4, cn))["width"].get<int>());
  // IR: u16 amplitudes at the depth camera's pixels (registered to it), not all one value.
  const WsMessage& ir = got["ir"];
  const std::uint32_t in = static_cast<std::uint8_t>(ir.data[0]) | static_cast<std::uint8_t>(ir.data[1]) << 8;
  const json ih = json::parse(ir.data.substr(4, in));
  EXPECT_EQ(ih["encoding"], "u16");
  EXPECT_EQ(ih["width"], w);
  EXPECT_EQ(ih["height"], ht);
  ASSERT_EQ(ir.data.size(), 4 + in + static_cast<size_t>(w * ht * 2));
  std::set<int> values;
  for (size_t i = 4 + in; i + 1 < ir.data.size() && values.size() < 50; i += 2 * 97)
    values.insert(static_cast<std::uint8_t>(ir.data[i]) | static_cast<std::uint8_t>(ir.data[i + 1]) << 8);
  EXPECT_GE(values.size(), 10u) << "the IR image is flat";
}

// The socket's `record`: the frames the server processes go into a BOP recording under its
// --record-dir that reads back (io/bop_scene.hpp) with every frame written, in time order, with
// the camera and table the server had: the car nearer than the table where the simulator put it,
// a bare table point at the table's depth. Bad names, a second start, an existing name and a
// server without a recording folder are refused with the reason.
TEST(Web, RecordWritesTheProcessedFramesAsABopRecording) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("flowput_web_record_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  {
    WebServed off;  // no record_dir
    JsonSocket s(off.port());
    const json e = s.send_and_reply({{"record", {{"name", "clip"}}}});
    EXPECT_EQ(error_code(e), "FAILED_PRECONDITION");
    EXPECT_NE(e.dump().find("--record-dir"), std::string::npos) << e.dump();
  }
  web::WebServerConfig w;
  w.record_dir = dir;
  for (const auto& [x, y, yaw] : {std::tuple{0.1, -0.05, 30.0}, std::tuple{-0.2, 0.15, -50.0}}) {
    WebServed served(w, "", x, y, yaw);
    JsonSocket s(served.port());
    const std::string name = "clip" + std::to_string(x > 0);
    json r = s.send_and_reply({{"record", json::object()}});
    ASSERT_TRUE(r.contains("response")) << r.dump();
    EXPECT_FALSE(r["response"]["recording"].get<bool>());
    EXPECT_EQ(error_code(s.send_and_reply({{"record", {{"name", "../up"}}}})), "INVALID_ARGUMENT");
    EXPECT_EQ(error_code(s.send_and_reply({{"record", {{"name", "a"}, {"stop", true}}}})), "INVALID_ARGUMENT");
    EXPECT_EQ(error_code(s.send_and_reply({{"record", {{"nme", "a"}}}})), "INVALID_ARGUMENT");
    r = s.send_and_reply({{"record", {{"name", name}}}});
    ASSERT_TRUE(r.contains("response")) << r.dump();
    EXPECT_TRUE(r["response"]["recording"].get<bool>());
    EXPECT_EQ(r["response"]["directory"], (dir / name).string());
    EXPECT_EQ(error_code(s.send_and_reply({{"record", {{"name", "other"}}}})), "FAILED_PRECONDITION");
    const std::int64_t at = served.rt->status().frames_processed;
    ASSERT_TRUE(served.rt->wait_for_frames(at + 12, 60));
    r = s.send_and_reply({{"record", {{"stop", true}}}});
    ASSERT_TRUE(r.contains("response")) << r.dump();
    const json& rep = r["response"];
    EXPECT_FALSE(rep["recording"].get<bool>());
    EXPECT_EQ(rep["error"], "");
    const std::int64_t written = rep["frames_written"].get<std::int64_t>();
    // At least the 12 frames waited for (the first may have come just before the start); every
    // frame offered is written or counted as dropped.
    EXPECT_GE(written + rep["frames_dropped"].get<std::int64_t>(), 11);
    EXPECT_GT(written, 0);
    EXPECT_EQ(error_code(s.send_and_reply({{"record", {{"name", name}}}})), "ALREADY_EXISTS");

    const BopScene scene = BopScene::open(dir / name);
    ASSERT_EQ(static_cast<std::int64_t>(scene.num_frames()), written);
    double last_t = -1;
    for (size_t i = 0; i < scene.num_frames(); ++i) {
      const BopFrame f = scene.read_frame(i);
      EXPECT_GT(f.timestamp_s, last_t);
      last_t = f.timestamp_s;
      ASSERT_FALSE(f.depth.empty());
      const Pose T_camera_table = f.T_camera_world;
      auto depth_at = [&](double px, double py, double* expected) {
        const Eigen::Vector3d p = (T_camera_table.cast<double>() * Eigen::Vector3d(px, py, 0));
        const auto uv = f.camera.project(p);
        *expected = p.z();
        return static_cast<double>(f.depth.at(static_cast<int>(std::lround(uv->x())), static_cast<int>(std::lround(uv->y()))));
      };
      double table_z = 0;
      // The car's top about 3 cm above the table (sim/shapes toy_car): nearer by > 1 cm.
      const double car = depth_at(x, y, &table_z);
      EXPECT_LT(car, table_z - 0.01) << "frame " << i;
      // A bare table point: within 1 cm of the table's depth there (ToF noise ~1 mm at 1 m).
      const double d = depth_at(-x, -y - 0.2, &table_z);
      EXPECT_NEAR(d, table_z, 0.01) << "frame " << i;
    }
  }
  std::filesystem::remove_all(dir);
}
