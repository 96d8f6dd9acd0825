// Viewers in the running system: elements laid out where the viewer's eye sees them (not behind a
// tall mug), checked against the mug's true geometry; Surface/SetViewers and GetViewers; bad
// viewers refused with nothing lost; an element whose viewer is not at the table; a label docked to
// a side of a moving car; the config's `viewers` key; viewers kept in the state file over a restart.
#include <gtest/gtest.h>
#include <grpcpp/grpcpp.h>

#include <filesystem>
#include <fstream>

#include "core/error.hpp"
#include "io/mesh_io.hpp"
#include "flowput/v1/surface.grpc.pb.h"
#include "sensor/sim_source.hpp"
#include "server/client.hpp"
#include "server/grpc_server.hpp"
#include "server/request_error.hpp"
#include "server/runtime.hpp"
#include "server/scene_convert.hpp"
#include "server/server_config.hpp"
#include "sim/shapes.hpp"
#include "served.hpp"
#include "test_wait.hpp"

namespace fs = std::filesystem;
namespace v1 = ::flowput::v1;
using namespace flowput;
using namespace flowput::server;

namespace {

// The simulator's mug (sim/shapes.cpp): a cylinder of radius 4 cm, 9.5 cm tall, at kMug.
const Eigen::Vector2f kMug(0.0f, 0.10f);
constexpr float kMugRadius = 0.040f, kMugHeight = 0.095f;

sim::Scenario scenario() {
  const std::string yaml =
      "name: viewers_test\nframes: 100000\ntable: {size: [1.6, 1.0], base: wood}\n"
      "objects:\n  - name: car\n    model: toy_car\n    pose: [0.3, -0.15, 0]\n"
      "clutter:\n  - {model: mug, pose: [0.0, 0.10, 90], color: [200, 60, 50]}\n";
  return sim::parse_scenario(yaml, "viewers_test.yaml", fs::temp_directory_path());
}

// Ground truth: the share of the placed element's rectangle (10 × 10 points) from which the eye
// is seen past the mug's cylinder (the line of sight from the table point rises linearly to the eye).
double seen_past_the_mug(const Placement& p, Eigen::Vector2f size, const Eigen::Vector3f& eye) {
  layout::Element le;
  le.width = size.x(), le.height = size.y();
  const auto c = layout::element_rect(le, {p.centre.x(), p.centre.y(), p.scale, p.angle}).corners();
  const Eigen::Vector2f o = c[0], ex = c[1] - c[0], ey = c[3] - c[0];
  int seen = 0;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) {
      const Eigen::Vector2f q = o + (i + 0.5f) / 10 * ex + (j + 0.5f) / 10 * ey;
      bool hidden = false;
      for (int k = 1; k <= 400 && !hidden; ++k) {
        const float t = k / 400.0f;
        const Eigen::Vector2f xy = q + t * (eye.head<2>() - q);
        hidden = (xy - kMug).norm() <= kMugRadius && t * eye.z() <= kMugHeight;
      }
      seen += !hidden;
    }
  return seen / 100.0;
}

std::string car_ply() {
  const fs::path p = fs::temp_directory_path() / ("flowput_viewers_test_car_" + std::to_string(::getpid()) + ".ply");
  save_ply(p.string(), sim::make_shape("toy_car"));
  std::ifstream in(p, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  fs::remove(p);
  return bytes;
}

// The viewers' scenario served, with its simulator (the ground truth) and a client.
struct Viewed : test::Served {
  sensor::SimSource* sim;
  std::unique_ptr<Client> client;
  explicit Viewed(ServerConfig cfg = {}, fs::path state_file = {})
      : Viewed(std::make_unique<sensor::SimSource>(scenario()), std::move(cfg), std::move(state_file)) {}
  LayoutReport settled(int extra = 3) {
    const std::uint64_t from = client->get_layout().updates;
    rt->background().wait_for_updates(from + static_cast<std::uint64_t>(extra), test::wait_s(20));
    return client->get_layout();
  }

 private:
  Viewed(std::unique_ptr<sensor::SimSource>&& src, ServerConfig cfg, fs::path state_file)
      : Viewed(src.get(), std::move(src), std::move(cfg), std::move(state_file)) {}
  Viewed(sensor::SimSource* s, std::unique_ptr<sensor::SimSource>&& src, ServerConfig cfg, fs::path state_file)
      : test::Served(std::move(src), std::move(cfg), {}, std::move(state_file)), sim(s), client(std::make_unique<Client>(options())) {}
};

ElementSpec label(const std::string& viewer) {
  ElementSpec e;
  e.id = "label";
  e.content = std::make_shared<render::RgbaImage>(80, 60, render::Rgba8{40, 160, 220, 255});
  e.size = {0.08f, 0.06f};
  e.anchor.point = Eigen::Vector3f(kMug.x(), kMug.y() + 0.06f, 0);  // just north of the mug: behind it from the south seat
  e.viewer = viewer;
  return e;
}

TEST(Viewers, AnElementIsPlacedWhereItsViewerSeesItAndFacesThem) {
  Viewed s;
  const Eigen::Vector3f eye = s.rt->scene().viewers().at(0).eye;  // the south seat
  ASSERT_EQ(s.rt->scene().viewers().at(0).name, "south");
  // Control: laid out for nobody, it sits at its anchor in the mug's shadow.
  s.client->put_element(label("none"));
  const Placement blind = s.settled().placements.at(0);
  ASSERT_TRUE(blind.visible) << blind.reason;
  EXPECT_LT(seen_past_the_mug(blind, {0.08f, 0.06f}, eye), 0.6) << "the control must start hidden behind the mug";
  // For the south viewer: moved to where the eye sees at least 95 % of it (the layout's bound is
  // 5 % hidden on its 4 mm map; 3 % more for the map's one-cell shadow boundary), and turned to the eye.
  ElementSpec e = label("");
  s.client->update_element(e, {"viewer"});
  const Placement seen = s.settled(5).placements.at(0);
  ASSERT_TRUE(seen.visible) << seen.reason;
  EXPECT_GE(seen_past_the_mug(seen, {0.08f, 0.06f}, eye), 0.92);
  const float facing = layout::facing_towards(seen.anchor_table, eye);
  EXPECT_LE(std::abs(seen.angle - facing), std::numbers::pi_v<float> / 4 + 1e-4f) << "within its ±45° of facing the viewer";
  EXPECT_LT((seen.centre - seen.anchor_table).norm(), 0.25f) << "still near its anchor";
}

TEST(Viewers, SetAndGetOverTheApiAndBadViewersLoseNothing) {
  Viewed s;
  auto surface = v1::Surface::NewStub(grpc::CreateChannel(s.grpc->address(), grpc::InsecureChannelCredentials()));
  auto set = [&](std::vector<std::tuple<std::string, Eigen::Vector3f, bool>> vs) {
    v1::SetViewersRequest req;
    for (const auto& [name, eye, left] : vs) {
      v1::Viewer* v = req.add_viewers();
      v->set_name(name);
      v->mutable_eye_table()->set_x(eye.x());
      v->mutable_eye_table()->set_y(eye.y());
      v->mutable_eye_table()->set_z(eye.z());
      v->set_left_handed(left);
    }
    grpc::ClientContext ctx;
    v1::SurfaceResponse resp;
    return surface->SetViewers(&ctx, req, &resp);
  };
  auto get = [&] {
    grpc::ClientContext ctx;
    v1::GetViewersResponse resp;
    EXPECT_TRUE(surface->GetViewers(&ctx, v1::GetViewersRequest{}, &resp).ok());
    return resp;
  };
  ASSERT_TRUE(set({{"ana", {0.9f, 0.0f, 0.5f}, true}, {"ben", {0.0f, 0.8f, 0.4f}, false}}).ok());
  v1::GetViewersResponse got = get();
  ASSERT_EQ(got.viewers_size(), 2);
  EXPECT_EQ(got.viewers(0).name(), "ana");
  EXPECT_TRUE(got.viewers(0).left_handed());
  EXPECT_FLOAT_EQ(static_cast<float>(got.viewers(1).eye_table().y()), 0.8f);

  const std::pair<std::vector<std::tuple<std::string, Eigen::Vector3f, bool>>, std::string> bad[] = {
      {{{"far", {0.0f, -6.0f, 0.45f}, false}}, "outside the room"},
      {{{"under", {0.0f, -0.7f, -0.1f}, false}}, "above the table"},
      {{{"twin", {0.0f, -0.7f, 0.4f}, false}, {"twin", {0.0f, 0.7f, 0.4f}, false}}, "named twice"},
      {{{"none", {0.0f, -0.7f, 0.4f}, false}}, "needs a name"},
      {{}, "at least one viewer"},
  };
  for (const auto& [vs, says] : bad) {
    const grpc::Status st = set(vs);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << says;
    EXPECT_NE(st.error_message().find(says), std::string::npos) << st.error_message();
    EXPECT_EQ(get().viewers_size(), 2) << "a refused request keeps the viewers before (" << says << ")";
  }
  // An element for a viewer who is not at the table: hidden, and the reason names them.
  s.client->put_element(label("carl"));
  const Placement p = s.settled().placements.at(0);
  EXPECT_FALSE(p.visible);
  EXPECT_NE(p.reason.find("'carl'"), std::string::npos) << p.reason;
}

TEST(Viewers, ARestartKeepsTheViewersInTheStateFile) {
  // Viewers set over the API are written to the state file with the models; a server started on
  // that file has them (not the config's), with their eyes and hands; a refused SetViewers leaves
  // the file's viewers as they were; a state file whose viewers are broken is an error naming it.
  const fs::path dir = fs::temp_directory_path() / ("flowput_viewers_state_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path state = dir / "state.json";
  const layout::Viewer ana{"ana", {0.9f, 0.05f, 0.5f}, layout::Hand::left}, ben{"ben", {-0.1f, 0.8f, 0.4f}, layout::Hand::right};
  {
    Viewed s({}, state);
    EXPECT_EQ(s.rt->scene().viewers().at(0).name, "south");  // no viewers kept yet: the default seats
    s.rt->set_viewers({ana, ben});
    EXPECT_THROW(s.rt->set_viewers({{"far", {0.0f, -6.0f, 0.45f}, layout::Hand::right}}), RequestError);
  }
  ServerConfig cfg;
  cfg.viewers = {{"east", {1.05f, 0.0f, 0.45f}, layout::Hand::right}};  // the config's: the state file's win
  {
    Viewed s(cfg, state);
    const std::vector<layout::Viewer> got = s.rt->scene().viewers();
    ASSERT_EQ(got.size(), 2u);
    for (size_t i = 0; i < 2; ++i) {
      const layout::Viewer& want = i == 0 ? ana : ben;
      EXPECT_EQ(got[i].name, want.name);
      EXPECT_EQ(got[i].hand, want.hand);
      EXPECT_LT((got[i].eye - want.eye).norm(), 1e-6f);
    }
    // The layout uses them: an element for ana is laid out (not "not at the table").
    s.client->put_element(label("ana"));
    const Placement p = s.settled().placements.at(0);
    EXPECT_TRUE(p.visible) << p.reason;
  }
  {
    std::ifstream in(state);
    std::string text((std::istreambuf_iterator<char>(in)), {});
    const size_t at = text.find("\"left\"");
    ASSERT_NE(at, std::string::npos) << text;
    text.replace(at, 6, "\"both\"");
    std::ofstream(state) << text;
  }
  try {
    Viewed s(cfg, state);
    ADD_FAILURE() << "a broken viewer in the state file must be refused";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(state.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("ana"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(Viewers, ADockedLabelKeepsToItsSideOfTheCarAsItMoves) {
  // Docked "left" of the car as the south viewer sees it: beyond the car's outline on that side,
  // and still there after the car moved 12 cm east.
  Viewed s;
  auto stream = s.client->subscribe(true);
  s.client->register_model_bytes("car", car_ply(), "ply");
  int car = 0;
  Event ev;
  while (car == 0 && stream->next(ev))
    if (ev.kind == EventKind::object_recognised) car = ev.object.object_id;
  ASSERT_GT(car, 0);
  ElementSpec e = label("");
  e.size = {0.06f, 0.03f};
  e.anchor = ElementAnchor{car, Eigen::Vector3f::Zero()};
  e.dock = layout::DockSide::left;
  s.client->put_element(e);
  auto truth = [&] { return s.sim->simulator().state_at(s.sim->last_frame_truth().timestamp_s, s.sim->overrides()).T_table_object[0]; };
  const Eigen::Vector3f eye = s.rt->scene().viewers().at(0).eye;
  auto check = [&](const char* when) {
    const Placement p = s.settled(8).placements.at(0);
    ASSERT_TRUE(p.visible) << when << ": " << p.reason;
    const Eigen::Vector2f c = truth().translation().head<2>();
    // Left as the south viewer sees the car: perpendicular to the line from the car to the eye.
    const Eigen::Vector2f left = layout::dock_direction(layout::DockSide::left, c, eye), off = p.centre - c;
    // Beyond the car's outline that way (its 10 × 5 cm footprint reaches ≥ 5 cm along any
    // direction this close to its long axis), and within the docking wedge the layout holds
    // (CostConfig::dock_wedge, ±45° seen from the anchor) plus 5° for the served pose and the
    // map's 5 mm cells at ≈ 15 cm. Where in the wedge is the cost's choice (sight, arm, clutter).
    const float along = off.dot(left), across = std::abs(off.x() * left.y() - off.y() * left.x());
    EXPECT_GT(along, 0.05f) << when;
    EXPECT_LT(std::atan2(across, along), (45.0f + 5.0f) * static_cast<float>(M_PI / 180)) << when << ": beside it on that side, " << across * 100
                                                                                          << " cm across at " << along * 100 << " cm along";
  };
  check("at rest");
  for (int k = 1; k <= 8; ++k) {
    Pose T = Pose::Identity();
    T.translation() = Eigen::Vector3f(0.3f + 0.015f * static_cast<float>(k), -0.15f, 0);
    s.client->set_object_pose("car", T);
    std::this_thread::sleep_for(test::wait_ms(100));
  }
  std::this_thread::sleep_for(test::wait_ms(500));
  check("after the car moved 12 cm");
}

TEST(Viewers, ADockSideThatIsNoneOfTheFourIsRefused) {
  // What a request carries (the C++ client sends the enum, so the string comes from other clients).
  v1::Element el;
  el.set_element_id("label");
  el.set_dock("above");
  try {
    from_proto(el, SceneLimits{}, false);
    ADD_FAILURE() << "dock 'above' accepted";
  } catch (const RequestError& e) {
    EXPECT_EQ(e.code(), RequestError::Code::invalid_argument);
    EXPECT_NE(std::string(e.what()).find("dock 'above'"), std::string::npos) << e.what();
  }
  el.set_dock("back");
  EXPECT_EQ(from_proto(el, SceneLimits{}, false).dock, layout::DockSide::back);
}

TEST(Viewers, ConfigFileNamesSeatsOrEyes) {
  const fs::path f = fs::temp_directory_path() / ("flowput_viewers_" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(f) << "viewers:\n  - east\n  - {name: kid, eye: [0.0, -0.7, 0.3], hand: left}\n";
  const ServerConfig c = load_server_config(f);
  ASSERT_EQ(c.viewers.size(), 2u);
  EXPECT_EQ(c.viewers[0].name, "east");
  EXPECT_GT(c.viewers[0].eye.x(), 0.8f);  // beyond the map's east edge
  EXPECT_EQ(c.viewers[1].hand, layout::Hand::left);
  EXPECT_FLOAT_EQ(c.viewers[1].eye.z(), 0.3f);
  for (const auto& [text, says] : std::vector<std::pair<std::string, std::string>>{
           {"viewers:\n  - up\n", "no such seat"},
           {"viewers:\n  - {name: far, eye: [0, 9, 0.4]}\n", "outside the room"},
           {"viewers:\n  - {name: k, eye: [0, 0]}\n", "[x, y, z]"},
           {"viewers:\n  - {name: k, eye: [0, -0.7, 0.4], hand: both}\n", "right or left"},
           {"viewers:\n  - {name: k, eye: [0, -0.7, 0.4], colour: red}\n", "unknown key"},
           {"viewers: []\n", "non-empty list"}}) {
    std::ofstream(f) << text;
    try {
      load_server_config(f);
      ADD_FAILURE() << "accepted: " << text;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(f.filename().string()), std::string::npos) << "names the file: " << e.what();
    }
  }
  fs::remove(f);
}

}  // namespace
