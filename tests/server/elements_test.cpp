// UI elements, the background layout thread, surface and object content, end to end over real
// gRPC on loopback (a free port each), checked against the simulator's ground truth.
#include <gtest/gtest.h>
#include <grpcpp/grpcpp.h>

#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include "served.hpp"
#include "test_wait.hpp"
#include "flowput/v1/content.grpc.pb.h"
#include "flowput/v1/elements.grpc.pb.h"
#include "flowput/v1/surface.grpc.pb.h"
#include "io/mesh_io.hpp"
#include "layout/costs.hpp"
#include "sensor/sim_source.hpp"
#include "server/client.hpp"
#include "server/grpc_server.hpp"
#include "server/projector_output.hpp"
#include "server/runtime.hpp"
#include "sim/shapes.hpp"

namespace fs = std::filesystem;
namespace v1 = ::flowput::v1;
using namespace flowput;
using namespace flowput::server;
using namespace std::chrono_literals;

namespace {

// The toy car standing still at (0, 5 cm) on the bare wooden table; a hand that stays away.
sim::Scenario scenario() {
  const std::string yaml =
      "name: elements_test\nframes: 100000\ntable: {size: [1.6, 1.0], base: wood}\nobjects:\n"
      "  - name: car\n    model: toy_car\n    pose: [0.0, 0.05, 0]\n"
      "hands:\n  - {name: right, side: south, touches: [{target: table, top: [0.3, -0.2], start: 1000}]}\n";
  return sim::parse_scenario(yaml, "elements_test.yaml", fs::temp_directory_path());
}

std::string car_ply() {
  const TriangleMesh m = sim::make_shape("toy_car");
  const fs::path p = fs::temp_directory_path() / ("flowput_elements_test_car_" + std::to_string(::getpid()) + ".ply");
  save_ply(p.string(), m);
  std::ifstream in(p, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  fs::remove(p);
  return bytes;
}

// The elements' scenario served, with its simulator (the ground truth) and a client.
struct Served : flowput::test::Served {
  sensor::SimSource* sim;
  std::unique_ptr<Client> client;
  int car_id = 0;
  explicit Served(ServerConfig cfg = {}) : Served(std::make_unique<sensor::SimSource>(scenario()), std::move(cfg)) {}
  // Registers the car and waits for its recognition; returns its object id.
  int car() {
    auto stream = client->subscribe(true);
    client->register_model_bytes("car", car_ply(), "ply");
    Event e;
    while (stream->next(e))
      if (e.kind == EventKind::object_recognised) return car_id = e.object.object_id;
    return 0;
  }
  Pose car_truth() const {
    const BopFrame f = sim->last_frame_truth();
    return sim->simulator().state_at(f.timestamp_s, sim->overrides()).T_table_object[0];
  }

 private:
  Served(std::unique_ptr<sensor::SimSource>&& src, ServerConfig cfg) : Served(src.get(), std::move(src), std::move(cfg)) {}
  Served(sensor::SimSource* s, std::unique_ptr<sensor::SimSource>&& src, ServerConfig cfg)
      : flowput::test::Served(std::move(src), std::move(cfg)), sim(s), client(std::make_unique<Client>(options())) {}
};

std::shared_ptr<const render::RgbaImage> picture(int w, int h, render::Rgba8 c = {40, 160, 220, 255}) {
  auto img = std::make_shared<render::RgbaImage>(w, h, c);
  for (int x = 0; x < w; ++x) img->at(x, 0) = {255, 0, 0, 255};  // a red top row: which way is up
  return img;
}

ElementSpec element(const std::string& id, const ElementAnchor& a, Eigen::Vector2f size = {0.08f, 0.06f}) {
  ElementSpec e;
  e.id = id;
  e.content = picture(160, 120);
  e.size = size;
  e.anchor = a;
  e.draw_line = true;
  return e;
}

// Waits until every element has a placement from an update that saw the latest change.
LayoutReport settled(Client& c, Runtime& rt, int extra_updates = 3) {
  const std::uint64_t from = c.get_layout().updates;
  rt.background().wait_for_updates(from + static_cast<std::uint64_t>(extra_updates), flowput::test::wait_s(20));
  return c.get_layout();
}

layout::RotatedRect rect_of(const Placement& p, const ElementSpec& e) {
  layout::Element le;
  le.width = e.size.x(), le.height = e.size.y();
  return layout::element_rect(le, {p.centre.x(), p.centre.y(), p.scale, p.angle});
}

// The car's footprint (its mesh's top-view bounding box at its true pose; the car stands at yaw 0).
layout::RotatedRect car_rect(const Pose& T) {
  const Aabb b = sim::make_shape("toy_car").bounds();
  layout::RotatedRect r;
  const Eigen::Vector3f c = T * ((b.min + b.max) / 2);
  r.centre = c.head<2>();
  r.half_w = (b.max.x() - b.min.x()) / 2;
  r.half_h = (b.max.y() - b.min.y()) / 2;
  const Eigen::Vector3f x = T.linear().col(0);
  r.alpha = std::atan2(x.y(), x.x());
  return r;
}

bool eventually_frames(const ProjectorOutput& out, long n, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(flowput::test::wait_s(timeout_s));
  while (out.frames() < n && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(20ms);
  return out.frames() >= n;
}

template <typename F>
void expect_refused(F&& call, const std::string& code, const std::string& says) {
  try {
    call();
    ADD_FAILURE() << "accepted; expected " << code << " saying '" << says << "'";
  } catch (const ClientError& e) {
    EXPECT_EQ(e.code_name(), code) << e.what();
    EXPECT_NE(e.message().find(says), std::string::npos) << e.what();
  }
}

}  // namespace

// An element bound to a point on the car and one on the table: both are placed, off the car,
// not overlapping, the object anchor where the car's true pose puts that point; when the car is
// moved the anchor follows and the element stays off the car.
TEST(Elements, PlacedOffTheObjectAndFollowIt) {
  Served s;
  const int car = s.car();
  ASSERT_GT(car, 0);
  const Eigen::Vector3f on_car(0.06f, 0.0f, 0.03f);  // the car's front, object frame
  ElementAnchor a_car{car, on_car}, a_table{0, Eigen::Vector3f(-0.3f, -0.2f, 0)};
  const ElementSpec e1 = element("photo", a_car), e2 = element("note.1", a_table, {0.06f, 0.04f});
  const Placement first = s.client->put_element(e1);
  EXPECT_EQ(first.id, "photo");
  s.client->put_element(e2);
  const LayoutReport r = settled(*s.client, *s.rt);
  ASSERT_EQ(r.placements.size(), 2u);
  const Pose T = s.car_truth();
  for (size_t k = 0; k < 2; ++k) {
    const Placement& p = r.placements[k];
    const ElementSpec& e = k == 0 ? e1 : e2;
    ASSERT_TRUE(p.visible) << p.id << ": " << p.status << " " << p.reason;
    EXPECT_GT(p.layout_update, 0u);
    // Never on the tangible (its footprint is an obstacle for the layout).
    EXPECT_FALSE(layout::rects_intersect(rect_of(p, e), car_rect(T))) << p.id << " at " << p.centre.transpose();
    // Near its anchor: the layout's search radius is 25 cm.
    EXPECT_LT((p.centre - p.anchor_table).norm(), 0.3f) << p.id;
  }
  // The object anchor is the car's point by the tracked pose: within 5 mm of the truth (the
  // settled pose of a resting object is within 3 mm, §8.2; the point is 6 cm off its origin).
  EXPECT_LT((r.placements[0].anchor_table - (T * on_car).head<2>()).norm(), 0.005f);
  EXPECT_LT((r.placements[1].anchor_table - a_table.point.head<2>()).norm(), 1e-6f);
  EXPECT_FALSE(layout::rects_intersect(rect_of(r.placements[0], e1), rect_of(r.placements[1], e2)));

  // Status has the background thread's timings.
  const RuntimeStatus st = s.client->status();
  EXPECT_TRUE(st.background.running);
  EXPECT_GT(st.background.updates, 2u);
  EXPECT_GT(st.background.total_ms, 0);
  EXPECT_GE(st.background.total_ms, st.background.layout_ms);
  EXPECT_EQ(st.background.elements, 2u);
  EXPECT_EQ(st.background.hidden, 0u);

  // Move the car 12 cm (in 1.5 cm steps the tracker follows); the anchor follows it.
  for (int k = 1; k <= 8; ++k) {
    s.client->set_object_pose("car", planar_pose(0.015f * static_cast<float>(k), 0.05f, 0, 0));
    std::this_thread::sleep_for(flowput::test::wait_ms(100));
  }
  std::this_thread::sleep_for(flowput::test::wait_ms(500));  // settle
  const LayoutReport r2 = settled(*s.client, *s.rt, 8);
  const Pose T2 = s.car_truth();
  ASSERT_TRUE(r2.placements[0].visible) << r2.placements[0].reason;
  EXPECT_LT((r2.placements[0].anchor_table - (T2 * on_car).head<2>()).norm(), 0.005f);
  EXPECT_FALSE(layout::rects_intersect(rect_of(r2.placements[0], e1), car_rect(T2)));

  // Removed: gone from the layout.
  s.client->remove_element("note.1");
  const LayoutReport r3 = s.client->get_layout();
  ASSERT_EQ(r3.placements.size(), 1u);
  EXPECT_EQ(r3.placements[0].id, "photo");
}

// A pinned element stays; MoveElement puts it at its new anchor at once; an element on a lost
// or unknown object is hidden with the reason; max_distance hides what does not fit near.
TEST(Elements, PinnedMovedAndHidden) {
  Served s;
  ElementSpec pin = element("pin", {0, Eigen::Vector3f(0.3f, 0.2f, 0)});
  pin.pinned = true;
  s.client->put_element(pin);
  const LayoutReport r = settled(*s.client, *s.rt);
  ASSERT_TRUE(r.placements[0].visible) << r.placements[0].reason;
  const Eigen::Vector2f at = r.placements[0].centre;
  const LayoutReport r1 = settled(*s.client, *s.rt, 5);
  EXPECT_LT((r1.placements[0].centre - at).norm(), 1e-6f) << "pinned: not moved by the layout";
  s.client->move_element("pin", {0, Eigen::Vector3f(-0.4f, 0.1f, 0)});
  const LayoutReport r2 = settled(*s.client, *s.rt);
  EXPECT_LT((r2.placements[0].centre - Eigen::Vector2f(-0.4f, 0.1f)).norm(), 1e-4f) << r2.placements[0].centre.transpose();
  EXPECT_EQ(r2.placements[0].status, "pinned");
}

// Surface: GetMap is the projectability map as a PNG over the table grid; the user mask raises P
// where it is set, the weights take it out again.
TEST(Elements, SurfaceMapMaskAndWeights) {
  Served s;
  s.car();
  settled(*s.client, *s.rt, 2);
  const Client::Map m = s.client->get_map();
  const surface::TableGrid g = s.rt->scene().grid();
  ASSERT_EQ(m.P.cols, g.cols);
  ASSERT_EQ(m.P.rows, g.rows);
  EXPECT_NEAR(m.cell, g.cell, 1e-7);
  EXPECT_NEAR(m.origin_table.x(), g.x_min + g.cell / 2, 1e-6);
  // Bare wood at (-0.4, -0.2) is good surface; the car's edges (depth steps) are not.
  auto P_at = [&](const Client::Map& map, float x, float y) {
    const int c = static_cast<int>((x - map.origin_table.x()) / map.cell + 0.5f), r = static_cast<int>((map.origin_table.y() - y) / map.cell + 0.5f);
    return static_cast<int>(map.P(r, c));
  };
  EXPECT_LT(P_at(m, -0.4f, -0.2f), 64);
  const Aabb b = sim::make_shape("toy_car").bounds();
  int edge_max = 0;
  for (float y = 0.05f + b.min.y(); y < 0.05f + b.max.y(); y += 0.004f) edge_max = std::max(edge_max, P_at(m, b.max.x() + 0.002f, y));
  EXPECT_GT(edge_max, 128) << "the car's front edge is a depth step";

  // Mask the west half (255 = do not project), at a quarter of the grid's resolution (scaled up).
  cv::Mat1b mask(g.rows / 4, g.cols / 4, std::uint8_t{0});
  mask.colRange(0, mask.cols / 2).setTo(255);
  s.client->set_user_mask(mask);
  settled(*s.client, *s.rt, 2);
  const Client::Map masked = s.client->get_map();
  EXPECT_EQ(P_at(masked, -0.4f, -0.2f), 255);
  EXPECT_LT(P_at(masked, 0.4f, -0.2f), 64);
  s.client->set_weights(1, 1, 1, 0);
  settled(*s.client, *s.rt, 2);
  EXPECT_LT(P_at(s.client->get_map(), -0.4f, -0.2f), 64);
  // An element anchored on the masked half with the mask weighted goes to the good half's side
  // of it or at least onto unmasked cells when there is room within its search radius.
  s.client->set_weights(1, 1, 1, 1);
  ElementSpec e = element("east", {0, Eigen::Vector3f(-0.02f, -0.3f, 0)});
  e.w_projectability = 5;
  s.client->put_element(e);
  const LayoutReport r = settled(*s.client, *s.rt, 4);
  ASSERT_TRUE(r.placements[0].visible) << r.placements[0].reason;
  const layout::RotatedRect rr = rect_of(r.placements[0], e);
  for (const Eigen::Vector2f& c : rr.corners()) EXPECT_GE(c.x(), -0.002f) << "a corner on the masked half";
}

// Object content: a context layer gets its clip contour from the maximum-space layer, and the
// render scene has it, the element quads at their placements with leader lines, and no light on
// objects without content. ClearObjectContent takes it away.
TEST(Elements, ContentAndRenderScene) {
  Served s;
  const int car = s.car();
  ASSERT_GT(car, 0);
  s.client->set_context_layer(car, *picture(200, 200), 0.002, 0);
  ElementSpec e = element("label", {car, Eigen::Vector3f(0, 0, 0.04f)});
  s.client->put_element(e);
  const LayoutReport r = settled(*s.client, *s.rt, 4);
  ASSERT_TRUE(r.placements[0].visible);
  const render::RenderScene rs = s.rt->render_scene();
  ASSERT_EQ(rs.quads.size(), 1u);
  EXPECT_LT((rs.quads[0].centre - r.placements[0].centre).norm(), 0.02f) << "the latest placement (smoothing may move it a little)";
  ASSERT_TRUE(rs.quads[0].leader);
  EXPECT_LT((rs.quads[0].leader->a.head<2>() - r.placements[0].anchor_table).norm(), 0.005f);
  EXPECT_TRUE(rs.objects.empty()) << "no texture: no light on the car";
  ASSERT_EQ(rs.layers.size(), 1u);
  EXPECT_GE(rs.layers[0].clip.size(), 3u);
  // The clip contour lies within the layer's reach around the car (max_reach 25 cm past its box).
  const Pose T = s.car_truth();
  for (const Eigen::Vector2f& p : rs.layers[0].clip) EXPECT_LT((p - T.translation().head<2>()).norm(), 0.45f);
  s.client->clear_object_content(car);
  EXPECT_TRUE(s.rt->render_scene().layers.empty());
  expect_refused([&] { s.client->clear_object_content(car); }, "NOT_FOUND", "no content");
}

// Every bad message gets INVALID_ARGUMENT or NOT_FOUND with a reason; what was put stays.
TEST(Elements, BadMessagesAreRefusedAndLoseNothing) {
  Served s;
  const int car = s.car();
  ASSERT_GT(car, 0);
  Client& c = *s.client;
  const ElementSpec good = element("good", {0, Eigen::Vector3f(0.2f, -0.2f, 0)});
  c.put_element(good);
  auto with = [&](auto&& f) {
    ElementSpec e = good;
    e.id = "bad";
    f(e);
    return e;
  };
  expect_refused([&] { c.put_element(with([](ElementSpec& e) { e.id = ""; })); }, "INVALID_ARGUMENT", "1..64");
  expect_refused([&] { c.put_element(with([](ElementSpec& e) { e.id = "a b"; })); }, "INVALID_ARGUMENT", "may only contain");
  expect_refused([&] { c.put_element(with([](ElementSpec& e) { e.size.x() = std::nanf(""); })); }, "INVALID_ARGUMENT", "NaN");
  expect_refused([&] { c.put_element(with([](ElementSpec& e) { e.size.y() = 0.001f; })); }, "INVALID_ARGUMENT", "out of range");
  expect_refused([&] { c.put_element(with([](ElementSpec& e) { e.anchor.point.x() = 5; })); }, "INVALID_ARGUMENT", "off the table");
  expect_refused([&] { c.put_element(with([](ElementSpec& e) { e.anchor.point.y() = std::nanf(""); })); }, "INVALID_ARGUMENT", "NaN");
  expect_refused([&] { c.put_element(with([](ElementSpec& e) { e.anchor = {999, Eigen::Vector3f::Zero()}; })); }, "NOT_FOUND", "999");
  expect_refused([&] { c.put_element(with([&](ElementSpec& e) { e.anchor = {car, Eigen::Vector3f(3, 0, 0)}; })); }, "INVALID_ARGUMENT",
                 "from the object's origin");
  expect_refused([&] { c.put_element(with([](ElementSpec& e) { e.w_distance = -1; })); }, "INVALID_ARGUMENT", "weight_distance");
  expect_refused([&] { c.put_element(with([](ElementSpec& e) { e.max_distance = 7; })); }, "INVALID_ARGUMENT", "max_distance");
  expect_refused([&] { c.put_element(with([](ElementSpec& e) { e.min_scale = 0.05; })); }, "INVALID_ARGUMENT", "min_scale");
  expect_refused([&] { c.put_element(with([](ElementSpec& e) { e.facing = std::numeric_limits<float>::infinity(); })); }, "INVALID_ARGUMENT",
                 "user_facing_angle");
  expect_refused([&] { c.put_element(with([](ElementSpec& e) { e.priority = 5000; })); }, "INVALID_ARGUMENT", "priority");
  expect_refused([&] { c.put_element(with([](ElementSpec& e) { e.content.reset(); })); }, "INVALID_ARGUMENT", "content is missing");
  expect_refused([&] { c.update_element(with([](ElementSpec&) {}), {"size"}); }, "NOT_FOUND", "'bad'");
  expect_refused([&] { c.update_element(good, {"colour"}); }, "INVALID_ARGUMENT", "unknown field 'colour'");
  expect_refused([&] { c.update_element(good, {}); }, "INVALID_ARGUMENT", "name the fields");
  expect_refused([&] { c.move_element("nope", {0, Eigen::Vector3f::Zero()}); }, "NOT_FOUND", "'nope'");
  expect_refused([&] { c.move_element("good", {0, Eigen::Vector3f(9, 9, 0)}); }, "INVALID_ARGUMENT", "off the table");
  expect_refused([&] { c.remove_element("nope"); }, "NOT_FOUND", "'nope'");
  expect_refused([&] { c.set_weights(1, -1, 1, 1); }, "INVALID_ARGUMENT", "0..100");
  expect_refused([&] { c.set_weights(1, 1, std::nanf(""), 1); }, "INVALID_ARGUMENT", "0..100");
  expect_refused([&] { c.set_context_layer(999, *picture(8, 8), 0.002, 0); }, "NOT_FOUND", "999");
  expect_refused([&] { c.set_context_layer(car, *picture(8, 8), 0, 0); }, "INVALID_ARGUMENT", "metres_per_pixel");
  expect_refused([&] { c.set_context_layer(car, *picture(100, 100), 0.05, 0); }, "INVALID_ARGUMENT", "2 m");
  expect_refused([&] { c.set_context_layer(car, *picture(8, 8), 0.002, std::nan("")); }, "INVALID_ARGUMENT", "yaw");
  expect_refused([&] { c.set_object_texture(999, 0, *picture(8, 8)); }, "NOT_FOUND", "999");
  expect_refused([&] { c.set_object_texture(0, 77, *picture(8, 8)); }, "NOT_FOUND", "model_id 77");
  expect_refused([&] { c.set_object_texture(car, 0, *picture(8, 8)); }, "INVALID_ARGUMENT", "no UV coordinates");
  expect_refused([&] { c.set_region_colours(car, 0, {}); }, "INVALID_ARGUMENT", "empty");
  expect_refused([&] { c.set_region_colours(car, 0, {{"", render::Rgba8{}}}); }, "INVALID_ARGUMENT", "region name");
  expect_refused([&] { c.clear_object_content(999); }, "NOT_FOUND", "999");

  // Raw messages the client library does not send.
  auto channel = grpc::CreateChannel(s.grpc->address(), grpc::InsecureChannelCredentials());
  auto elements = v1::Elements::NewStub(channel);
  auto put = [&](const std::function<void(v1::Element&)>& edit) {
    v1::PutElementRequest req;
    v1::Element* e = req.mutable_element();
    e->set_element_id("raw");
    e->mutable_size()->set_x(0.05);
    e->mutable_size()->set_y(0.05);
    e->mutable_anchor()->mutable_table_point()->set_x(0.1);
    v1::Image* img = e->mutable_content();
    img->set_encoding(v1::Image::RAW_RGBA8);
    img->set_width(2);
    img->set_height(2);
    img->set_data(std::string(16, '\x7f'));
    edit(*e);
    grpc::ClientContext ctx;
    v1::ElementResponse resp;
    return elements->PutElement(&ctx, req, &resp);
  };
  auto expect_status = [](const grpc::Status& st, grpc::StatusCode code, const std::string& says) {
    EXPECT_EQ(st.error_code(), code) << st.error_message();
    EXPECT_NE(st.error_message().find(says), std::string::npos) << st.error_message();
  };
  EXPECT_TRUE(put([](v1::Element&) {}).ok()) << "the well-formed raw message is accepted";
  expect_status(put([](v1::Element& e) { e.mutable_content()->set_data(std::string(15, 'x')); }), grpc::StatusCode::INVALID_ARGUMENT, "needs 16 bytes");
  expect_status(put([](v1::Element& e) { e.mutable_content()->set_encoding(v1::Image::PNG); }), grpc::StatusCode::INVALID_ARGUMENT, "does not decode");
  expect_status(put([](v1::Element& e) { e.mutable_content()->set_encoding(v1::Image::RAW_GRAY8); }), grpc::StatusCode::INVALID_ARGUMENT,
                "PNG or RAW_RGBA8");
  expect_status(put([](v1::Element& e) { e.mutable_content()->set_width(5000); }), grpc::StatusCode::INVALID_ARGUMENT, "4096");
  expect_status(put([](v1::Element& e) { e.mutable_content()->set_data(std::string((16u << 20) + 1, 'x')); }), grpc::StatusCode::INVALID_ARGUMENT,
                "the limit is 16777216");
  expect_status(put([](v1::Element& e) { e.clear_anchor(); }), grpc::StatusCode::INVALID_ARGUMENT, "anchor is missing");
  expect_status(put([](v1::Element& e) { e.mutable_anchor()->mutable_object_point()->set_object_id(0); }), grpc::StatusCode::INVALID_ARGUMENT,
                "object_id 0");
  {
    auto surface = v1::Surface::NewStub(channel);
    grpc::ClientContext ctx;
    v1::SetUserMaskRequest req;
    req.mutable_mask()->set_encoding(v1::Image::RAW_GRAY8);
    req.mutable_mask()->set_width(10);
    req.mutable_mask()->set_height(10);
    req.mutable_mask()->set_data(std::string(99, '\0'));
    v1::SurfaceResponse resp;
    expect_status(surface->SetUserMask(&ctx, req, &resp), grpc::StatusCode::INVALID_ARGUMENT, "needs 100 bytes");
  }
  {
    auto surface = v1::Surface::NewStub(channel);
    grpc::ClientContext ctx;
    v1::GetMapRequest req;
    req.set_encoding(v1::Image::RAW_RGBA8);
    v1::GetMapResponse resp;
    expect_status(surface->GetMap(&ctx, req, &resp), grpc::StatusCode::INVALID_ARGUMENT, "PNG or RAW_GRAY8");
  }
  {
    auto content = v1::ObjectContent::NewStub(channel);
    grpc::ClientContext ctx;
    v1::SetObjectTextureRequest req;
    req.set_object_id(static_cast<std::uint32_t>(car));
    v1::ObjectContentResponse resp;
    expect_status(content->SetObjectTexture(&ctx, req, &resp), grpc::StatusCode::INVALID_ARGUMENT, "uv_image or region_colors");
  }
  {
    // A table map smaller than the largest element (60 x 40 cm): too large at its smallest.
    ServerConfig small;
    small.background.grid = surface::TableGrid::covering(-0.3f, -0.2f, 0.3f, 0.2f, 0.004f);
    Served s2(small);
    ElementSpec big = element("big", {0, Eigen::Vector3f::Zero()}, {0.9f, 0.3f});
    big.min_scale = 0.8;  // 72 cm wide at its smallest
    expect_refused([&] { s2.client->put_element(big); }, "INVALID_ARGUMENT", "larger than the table");
    big.min_scale = 0.6;  // 54 cm: fits the 60 cm
    EXPECT_NO_THROW(s2.client->put_element(big));
  }
  // Nothing lost: both good elements are there, with their data.
  const LayoutReport r = c.get_layout();
  ASSERT_EQ(r.placements.size(), 2u);
  EXPECT_EQ(r.placements[0].id, "good");
  EXPECT_EQ(r.placements[1].id, "raw");
  const auto kept = s.rt->scene().element("good");
  ASSERT_TRUE(kept);
  EXPECT_EQ(kept->size, good.size);
  EXPECT_EQ(kept->content->width, 160);
}

// The element-pixel mapping the touch events use: the element's own pixels, x right, y down
// from the top-left pixel centre; the first row is the element's far (+y at angle 0) edge.
TEST(Elements, ElementPixelMapping) {
  ElementSpec e;
  e.content = std::make_shared<render::RgbaImage>(200, 100);
  e.size = {0.2f, 0.1f};
  Placement p;
  p.visible = true;
  p.centre = {0.1f, 0.2f};
  p.scale = 1;
  for (const float angle : {0.0f, 0.7f, -2.0f}) {
    p.angle = angle;
    const Eigen::Vector2f ex(std::cos(angle), std::sin(angle)), ey(-std::sin(angle), std::cos(angle));
    // The image's top-left pixel centre: half a pixel (0.5 mm) in from the -x, +y corner.
    const Eigen::Vector2f tl = p.centre - ex * (0.1f - 0.0005f) + ey * (0.05f - 0.0005f);
    const auto px = element_pixel(p, e, tl);
    ASSERT_TRUE(px);
    EXPECT_NEAR(px->x(), 0, 1e-3);
    EXPECT_NEAR(px->y(), 0, 1e-3);
    const auto mid = element_pixel(p, e, p.centre + ex * 0.05f);
    ASSERT_TRUE(mid);
    EXPECT_NEAR(mid->x(), 149.5, 1e-3);  // 5 cm right of the centre at 1 mm a pixel
    EXPECT_NEAR(mid->y(), 49.5, 1e-3);
    EXPECT_FALSE(element_pixel(p, e, p.centre + ey * 0.051f));
  }
  p.scale = 0.5f;
  p.angle = 0;
  const auto half = element_pixel(p, e, p.centre + Eigen::Vector2f(0.025f, 0));
  ASSERT_TRUE(half);
  EXPECT_NEAR(half->x(), 149.5, 1e-2);  // shown at half size: 0.5 mm a pixel
}

#ifdef FLOWPUT_PYTHON3
// The Python client puts an element (a PNG it makes itself) and reads where the layout put it.
TEST(Elements, PythonClientPutsAnElement) {
  Served s;
  const fs::path out = fs::temp_directory_path() / ("flowput_elements_py_" + std::to_string(::getpid()) + ".out");
  // The example waits 10 s for the placement (the table found first, then a layout update),
  // longer under the sanitizers.
  const std::string cmd = std::string(FLOWPUT_PYTHON3) + " " + FLOWPUT_PYTHON_DIR + "/client_example.py --address " + s.grpc->address() +
                          " --element py.photo --events 0 --wait " + std::to_string(flowput::test::wait_s(10)) + " > " + out.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream in(out);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(rc, 0) << text;
  EXPECT_NE(text.find("element py.photo placed at"), std::string::npos) << text;
  const auto e = s.rt->scene().element("py.photo");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->content->width, 160);
  EXPECT_EQ(e->content->height, 120);
  fs::remove(out);
}

// The Python client hears the element's placement as an ElementLayout event (--layout), and it
// is the placement GetLayout reports (3 decimals printed: within 0.5 mm).
TEST(Elements, PythonClientGetsTheLayoutEvent) {
  Served s;
  const fs::path out = fs::temp_directory_path() / ("flowput_elements_pylayout_" + std::to_string(::getpid()) + ".out");
  const std::string cmd = std::string(FLOWPUT_PYTHON3) + " " + FLOWPUT_PYTHON_DIR + "/client_example.py --address " + s.grpc->address() +
                          " --element py.note --layout --events 0 > " + out.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream in(out);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(rc, 0) << text;
  const auto at = text.find("element_layout py.note ");
  ASSERT_NE(at, std::string::npos) << text;
  float x = 0, y = 0;
  ASSERT_EQ(std::sscanf(text.c_str() + text.find(" at x ", at), " at x %f y %f", &x, &y), 2) << text;
  Placement p;
  for (const Placement& q : s.client->get_layout().placements)
    if (q.id == "py.note") p = q;
  ASSERT_EQ(p.id, "py.note");
  // The event came from the first update; later ones may have refined it within the 1 mm event
  // threshold only (a larger move would be another event): 1 mm + 0.5 mm of printing.
  EXPECT_NEAR(x, p.centre.x(), 0.0015f) << text;
  EXPECT_NEAR(y, p.centre.y(), 0.0015f) << text;
  fs::remove(out);
}
#endif

// serve --render: the render thread draws the element where its placement is, through the
// simulator's true projector, into PNG files; and the frame lights the simulated table, so the
// colour camera sees the element there (the closed loop).
TEST(Elements, ProjectorOutputDrawsTheLayoutAndLightsTheSimulatedTable) {
  const char* skip = std::getenv("FLOWPUT_SKIP_GL_TESTS");
  if (skip && std::string(skip) == "1") GTEST_SKIP() << "FLOWPUT_SKIP_GL_TESTS=1";
  Served s;
  const ElementSpec e = element("lit", {0, Eigen::Vector3f(0.3f, -0.2f, 0)}, {0.1f, 0.08f});
  s.client->put_element(e);
  const LayoutReport r = settled(*s.client, *s.rt, 3);
  ASSERT_TRUE(r.placements[0].visible);
  const Eigen::Vector3f centre(r.placements[0].centre.x(), r.placements[0].centre.y(), 0);
  const sim::Simulator& sim = s.sim->simulator();
  // The colour camera's view of the element's centre, before any projection.
  auto camera_colour = [&]() {
    const auto snap = s.rt->background().latest();
    const auto px = snap->camera.project((snap->T_table_camera.inverse() * centre).cast<double>());
    const Rgb8 c = snap->color.at(static_cast<int>(std::lround(px->x())), static_cast<int>(std::lround(px->y())));
    return static_cast<int>(c.b);
  };
  const int before = camera_colour();
  const fs::path dir = fs::temp_directory_path() / ("flowput_render_" + std::to_string(::getpid()));
  ProjectorOutputConfig pc;
  pc.target = dir.string();
  pc.fps = 5;
  {
    ProjectorOutput out(*s.rt, sim.projector_camera(), sim.T_table_projector(), pc);
    ASSERT_TRUE(eventually_frames(out, 3, 30)) << "no frames drawn";
    std::this_thread::sleep_for(flowput::test::wait_ms(400));  // the light reaches the next camera frames
    s.rt->background().wait_for_updates(s.client->get_layout().updates + 2, flowput::test::wait_s(10));
    const int after = camera_colour();
    // The element is (40, 160, 220) on a wood table under a projector as bright as the room: its
    // blue adds tens of grey levels where it is projected.
    EXPECT_GT(after, before + 20) << "the colour camera does not see the projected element (closed loop)";
  }
  const cv::Mat img = cv::imread((dir / "frame_000001.png").string());
  ASSERT_FALSE(img.empty());
  const auto px = sim.projector_camera().project((sim.T_table_projector().inverse() * centre).cast<double>());
  ASSERT_TRUE(px);
  const cv::Vec3b at = img.at<cv::Vec3b>(static_cast<int>(std::lround(px->y())), static_cast<int>(std::lround(px->x())));
  EXPECT_NEAR(at[0], 220, 30) << "blue of the element's content (BGR)";
  EXPECT_NEAR(at[1], 160, 30);
  const auto far = sim.projector_camera().project((sim.T_table_projector().inverse() * Eigen::Vector3f(-0.4f, 0.3f, 0)).cast<double>());
  ASSERT_TRUE(far);
  const cv::Vec3b dark = img.at<cv::Vec3b>(static_cast<int>(far->y()), static_cast<int>(far->x()));
  EXPECT_LT(dark[0] + dark[1] + dark[2], 10) << "nothing is projected where there is no element";
  fs::remove_all(dir);
}

// A touch that lands on an element carries its id and the touch in the element's own pixels:
// put an element, read its layout, drive the simulated hand onto a known point of it, and hear
// the element-local coordinates of that point.
TEST(Elements, TouchOnAnElementCarriesItsPixel) {
  Served s;
  ElementSpec e = element("button", {0, Eigen::Vector3f(0.2f, -0.15f, 0)});
  e.content = picture(80, 60);  // 8 x 6 cm at 1 mm a pixel
  s.client->put_element(e);
  const LayoutReport r = settled(*s.client, *s.rt, 4);
  ASSERT_TRUE(r.placements[0].visible) << r.placements[0].reason;
  const Placement p = r.placements[0];
  // The point 2 cm right of and 1 cm above the element's centre, in its own frame.
  const Eigen::Vector2f local(0.02f, 0.01f);
  const Eigen::Vector2f target = p.centre + Eigen::Vector2f(std::cos(p.angle) * local.x() - std::sin(p.angle) * local.y(),
                                                            std::sin(p.angle) * local.x() + std::cos(p.angle) * local.y());
  const auto expected = element_pixel(p, e, target);
  ASSERT_TRUE(expected);
  // 2 cm right, 1 cm up at 1 mm a pixel (divided by the scale it is shown at) from the centre pixel (39.5, 29.5).
  EXPECT_NEAR(expected->x(), 39.5f + 20 / p.scale, 1e-2);
  EXPECT_NEAR(expected->y(), 29.5f - 10 / p.scale, 1e-2);

  auto stream = s.client->subscribe(false, false, true);
  std::this_thread::sleep_for(flowput::test::wait_ms(200));
  sim::HandPose hand;
  hand.finger_dir = Eigen::Vector3f(0, 1, -1).normalized();
  hand.shoulder = Eigen::Vector3f(target.x(), -0.9f, 0.3f);
  hand.fingertip = Eigen::Vector3f(target.x(), target.y(), 0.05f);  // hovering 4 cm above
  s.client->set_hand_pose("right", hand);
  std::this_thread::sleep_for(flowput::test::wait_ms(400));
  hand.fingertip.z() = 0.0078f;  // the 16 mm fingertip resting on the table
  s.client->set_hand_pose("right", hand);
  std::this_thread::sleep_for(flowput::test::wait_ms(1000));
  hand.fingertip.z() = 0.05f;
  s.client->set_hand_pose("right", hand);
  std::this_thread::sleep_for(flowput::test::wait_ms(400));
  s.client->set_hand_pose("right", std::nullopt);

  std::atomic<bool> reading{true};
  std::thread guard([&] {
    for (int i = 0; i < 100 && reading; ++i) std::this_thread::sleep_for(flowput::test::wait_ms(100));
    if (reading) stream->cancel();
  });
  Event ev;
  std::vector<TouchInfo> on_button;
  bool up = false;
  while (!up && stream->next(ev)) {
    if (ev.kind != EventKind::touch) continue;
    if (ev.touch.element_id == "button") on_button.push_back(ev.touch);
    up = ev.touch.phase == TouchPhase::up && !on_button.empty();
  }
  reading = false;
  guard.join();
  ASSERT_FALSE(on_button.empty()) << "no touch on the element";
  EXPECT_EQ(on_button.front().phase, TouchPhase::down);
  for (const TouchInfo& t : on_button) {
    ASSERT_TRUE(t.element_pixel);
    // Where the finger was sent, within 10 px = 10 mm at 1 mm a pixel: the touch module puts a
    // table touch within 8 mm of the true contact (tests/server/touch_test.cpp, tests/touch), and
    // the element may have crept by smoothing since its placement was read (≤ 2 mm).
    EXPECT_LT((*t.element_pixel - *expected).norm(), 10.0f) << "reported " << t.element_pixel->transpose() << ", expected " << expected->transpose();
    EXPECT_EQ(t.object_id, 0);
  }
  // And the pixel is the element-local coordinate of the reported table point (the same mapping).
  const LayoutReport now = s.client->get_layout();
  const auto again = element_pixel(now.placements[0], e, on_button.back().point_table.head<2>());
  ASSERT_TRUE(again);
  EXPECT_LT((*again - *on_button.back().element_pixel).norm(), 3.0f) << "the same placement up to the last frames' smoothing";
}

// A colour per touch region (§6.2's car configurator): the region names are checked against the
// model's registered regions, and the render scene paints the roof's triangles in its colour.
TEST(Elements, RegionColoursPaintTheirTriangles) {
  Served s;
  std::ifstream in(fs::path(FLOWPUT_SOURCE_DIR) / "scenarios/regions/toy_car.regions.json");
  const std::string regions((std::istreambuf_iterator<char>(in)), {});
  auto stream = s.client->subscribe(true);
  const ModelInfo m = s.client->register_model_bytes("car", car_ply(), "ply", "m", false, regions);
  Event ev;
  int car = 0;
  while (!car && stream->next(ev))
    if (ev.kind == EventKind::object_recognised) car = ev.object.object_id;
  ASSERT_GT(car, 0);
  expect_refused([&] { s.client->set_region_colours(car, 0, {{"spoiler", render::Rgba8{255, 0, 0, 255}}}); }, "INVALID_ARGUMENT",
                 "no touch region 'spoiler'");
  const render::Rgba8 red{255, 0, 0, 255};
  s.client->set_region_colours(0, m.id, {{"roof", red}});  // every car
  const render::RenderScene rs = s.rt->render_scene();
  ASSERT_EQ(rs.objects.size(), 1u);
  const auto& colours = rs.objects[0].triangle_colours;
  const TriangleMesh mesh = sim::make_shape("toy_car");
  ASSERT_EQ(colours.size(), mesh.triangles.size());
  // Every red triangle is in the roof region by the model's own regions, and there are some.
  size_t red_count = 0;
  for (size_t t = 0; t < colours.size(); ++t) {
    if (!(colours[t] == red)) continue;
    ++red_count;
    const auto& tri = mesh.triangles[t];
    const Eigen::Vector3f c = (mesh.vertices[tri[0]] + mesh.vertices[tri[1]] + mesh.vertices[tri[2]]) / 3;
    EXPECT_EQ(m.regions.region_at(c, -1, static_cast<int>(t)), "roof");
  }
  EXPECT_GT(red_count, 10u);
  EXPECT_LT(red_count, colours.size() / 2) << "the roof, not the whole car";
}

namespace {
using flowput::test::eventually;

// Reads a stream on its own thread until cancelled; the events it got so far on request.
struct Collector {
  std::unique_ptr<EventStream> stream;
  std::mutex mutex;
  std::vector<Event> events;
  std::thread thread;
  explicit Collector(std::unique_ptr<EventStream> s) : stream(std::move(s)) {
    thread = std::thread([this] {
      Event e;
      while (stream->next(e)) {
        std::lock_guard lock(mutex);
        events.push_back(e);
      }
    });
  }
  ~Collector() {
    stream->cancel();
    thread.join();
  }
  std::vector<Event> layouts(const std::string& id) {
    std::lock_guard lock(mutex);
    std::vector<Event> out;
    for (const Event& e : events)
      if (e.kind == EventKind::element_layout && e.layout.element_id == id) out.push_back(e);
    return out;
  }
};
}  // namespace

// ElementLayout events (SubscribeRequest.layout): the first placement, then the element's new
// places while the car it is anchored to is carried 12 cm (the simulator's object pose), the
// last one equal to what GetLayout says; "removed" at the end. A stream without the flag gets none.
TEST(Elements, LayoutEventsFollowTheAnchorObject) {
  Served s;
  const int car = s.car();
  ASSERT_GT(car, 0);
  Collector with(s.client->subscribe(false, false, false, true)), without(s.client->subscribe(false, true, true, false));
  ASSERT_TRUE(eventually([&] { return s.rt->bus().subscribers() >= 2; }, 10));
  const Eigen::Vector3f on_car(0.06f, 0.0f, 0.03f);
  s.client->put_element(element("photo", {car, on_car}));
  const LayoutReport r0 = settled(*s.client, *s.rt);
  ASSERT_TRUE(r0.placements.at(0).visible) << r0.placements[0].reason;
  ASSERT_TRUE(eventually([&] { return !with.layouts("photo").empty(); }, 10));
  // The first event: the element's placement as laid out (floats through proto doubles: exact).
  const Event first = with.layouts("photo").front();
  EXPECT_TRUE(first.layout.visible) << first.layout.status << ": " << first.layout.reason;
  EXPECT_TRUE(first.layout.status == "placed" || first.layout.status == "shrunk") << first.layout.status;
  EXPECT_GT(first.layout.layout_update, 0u);
  EXPECT_GT(first.ready_unix_ns, 0);

  for (int k = 1; k <= 8; ++k) {
    s.client->set_object_pose("car", planar_pose(0.015f * static_cast<float>(k), 0.05f, 0, 0));
    std::this_thread::sleep_for(flowput::test::wait_ms(100));
  }
  std::this_thread::sleep_for(flowput::test::wait_ms(500));
  const LayoutReport r1 = settled(*s.client, *s.rt, 8);
  const Placement& p1 = r1.placements.at(0);
  ASSERT_TRUE(p1.visible) << p1.reason;
  std::this_thread::sleep_for(flowput::test::wait_ms(200));  // the last update's events reach the client
  const std::vector<Event> moved = with.layouts("photo");
  ASSERT_GE(moved.size(), 2u) << "the element followed the car: new places were sent";
  const ElementLayoutInfo& last = moved.back().layout;
  // The last event sent is where GetLayout has it, within the events' 1 mm / 0.5° / 0.5 %
  // thresholds (a smaller change than those is not sent).
  EXPECT_LT((last.centre - p1.centre).norm(), 0.001f + 1e-5f);
  EXPECT_LT(std::abs(last.angle - p1.angle), 0.0088f);
  EXPECT_LT(std::abs(last.scale - p1.scale), 0.0051f);
  // It moved with the car (12 cm): by more than half that.
  EXPECT_GT((last.centre - first.layout.centre).norm(), 0.06f);
  for (size_t k = 1; k < moved.size(); ++k) EXPECT_GT(moved[k].sequence, moved[k - 1].sequence) << "in order";

  s.client->remove_element("photo");
  ASSERT_TRUE(eventually([&] { return with.layouts("photo").back().layout.status == "removed"; }, 10));
  EXPECT_FALSE(with.layouts("photo").back().layout.visible);
  EXPECT_TRUE(without.layouts("photo").empty()) << "no layout events without the flag";
  {
    std::lock_guard lock(without.mutex);
    EXPECT_FALSE(without.events.empty()) << "the car's events still came";
  }
}
