// Every unary gRPC request of proto/flowput/v1 through the server's own handlers and checks
// (grpc_server.cpp, Runtime, ModelRegistry, SceneState): an in-process GrpcServer on a free
// loopback port over a Runtime whose source is the simulator (a toy car on the table; the
// Runtime's threads are not started, so requests meet the state a server has before its first
// frame). Input: one byte choosing the RPC, then the request message's protobuf bytes. A
// malformed message is gRPC's to refuse; a refused request must come back as a client error
// (INVALID_ARGUMENT, NOT_FOUND, RESOURCE_EXHAUSTED, ...): INTERNAL or UNKNOWN is a finding, as is
// a crash. Not covered: Events/Subscribe (streams; the soak, bench/server/soak_bench.cpp) and
// Status/RestartSource (it waits for the capture thread, which does not run here).
//
// The server is made afresh after 500 inputs so that registered models and elements (limited to
// 64 and 256) do not fill up and turn every later request into RESOURCE_EXHAUSTED. The next one
// is built on another thread while the current one serves, and taken when it is ready (the
// first in LLVMFuzzerInitialize): a server takes seconds to build under the sanitizers (tens of
// seconds on a loaded machine), which inside one input would be libFuzzer's time-out (10 s an
// input) for an input that is not slow.
//
// FLOWPUT_FUZZ_WRITE_SEEDS=DIR: writes one valid request per RPC into DIR and exits (the seeds
// of fuzz/corpus/grpc).
#include <grpcpp/grpcpp.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cstdio>
#include <functional>
#include <future>
#include <memory>
#include <thread>

#include "flowput/v1/content.grpc.pb.h"
#include "flowput/v1/elements.grpc.pb.h"
#include "flowput/v1/models.grpc.pb.h"
#include "flowput/v1/simulation.grpc.pb.h"
#include "flowput/v1/status.grpc.pb.h"
#include "flowput/v1/surface.grpc.pb.h"
#include "fuzz_support.hpp"
#include "sensor/sim_source.hpp"
#include "server/grpc_server.hpp"
#include "server/runtime.hpp"
#include "sim/scenario.hpp"

namespace {

namespace v1 = ::flowput::v1;
using namespace flowput;

struct Served {
  std::unique_ptr<server::Runtime> rt;
  std::unique_ptr<server::GrpcServer> grpc;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::Models::Stub> models;
  std::unique_ptr<v1::Status::Stub> status;
  std::unique_ptr<v1::Simulation::Stub> simulation;
  std::unique_ptr<v1::Elements::Stub> elements;
  std::unique_ptr<v1::ObjectContent::Stub> content;
  std::unique_ptr<v1::Surface::Stub> surface;

  Served() {
    const std::string yaml =
        "name: fuzz_grpc\nframes: 10\ntable: {size: [1.6, 1.0], base: wood}\nobjects:\n  - name: car\n    model: toy_car\n"
        "    pose: [0.0, 0.05, 0]\nhands:\n  - {name: right, side: south, touches: [{target: table, top: [0.3, -0.2], start: 1000}]}\n";
    sensor::SimSourceConfig sc;
    sc.real_time = false;
    auto src = std::make_unique<sensor::SimSource>(sim::parse_scenario(yaml, "fuzz_grpc.yaml", fuzz::scratch_dir()), sc);
    // Models at most 0.3 m across (the server's limit is 1.5 m): every check of RegisterModel and
    // SetModelRegions still runs, but preparing a valid model for recognition grows with its
    // area, and a valid 1 m sliver took 13 s under ASan (0.6 s without): a time-out that is the
    // model's size, not a slow path.
    server::ServerConfig cfg;
    cfg.models.max_size = 0.3f;
    rt = std::make_unique<server::Runtime>(std::move(src), cfg);
    server::GrpcServerConfig g;
    g.listen = "127.0.0.1:0";
    grpc = std::make_unique<server::GrpcServer>(*rt, g);
    grpc::ChannelArguments args;
    args.SetMaxReceiveMessageSize(64 << 20);
    args.SetMaxSendMessageSize(64 << 20);
    channel = grpc::CreateCustomChannel(grpc->address(), grpc::InsecureChannelCredentials(), args);
    models = v1::Models::NewStub(channel);
    status = v1::Status::NewStub(channel);
    simulation = v1::Simulation::NewStub(channel);
    elements = v1::Elements::NewStub(channel);
    content = v1::ObjectContent::NewStub(channel);
    surface = v1::Surface::NewStub(channel);
  }
  ~Served() {
    grpc->shutdown();
    rt->stop();
  }
};

// Parses the request; false when the bytes are no such message (gRPC would refuse them).
template <typename Req>
bool parse(Req& req, std::string_view bytes) {
  return req.ParseFromArray(bytes.data(), static_cast<int>(bytes.size()));
}

using Call = std::function<grpc::Status(Served&, std::string_view, bool&)>;

// One entry per RPC: Stub member, request type, response type.
template <typename Req, typename Resp, typename Stub>
Call call(grpc::Status (Stub::*method)(grpc::ClientContext*, const Req&, Resp*), std::unique_ptr<Stub> Served::*stub) {
  return [method, stub](Served& s, std::string_view bytes, bool& parsed) {
    Req req;
    parsed = parse(req, bytes);
    if (!parsed) return grpc::Status::OK;
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
    Resp resp;
    return ((*(s.*stub)).*method)(&ctx, req, &resp);
  };
}

const std::vector<Call>& calls() {
  using S = Served;
  static const std::vector<Call> c = {
      call(&v1::Models::Stub::RegisterModel, &S::models),
      call(&v1::Models::Stub::ListModels, &S::models),
      call(&v1::Status::Stub::GetStatus, &S::status),
      call(&v1::Simulation::Stub::SetObjectPose, &S::simulation),
      call(&v1::Simulation::Stub::SetHandPose, &S::simulation),
      call(&v1::Simulation::Stub::ClearOverrides, &S::simulation),
      call(&v1::Simulation::Stub::GetSimState, &S::simulation),
      call(&v1::Elements::Stub::PutElement, &S::elements),
      call(&v1::Elements::Stub::UpdateElement, &S::elements),
      call(&v1::Elements::Stub::MoveElement, &S::elements),
      call(&v1::Elements::Stub::RemoveElement, &S::elements),
      call(&v1::Elements::Stub::GetLayout, &S::elements),
      call(&v1::ObjectContent::Stub::SetObjectTexture, &S::content),
      call(&v1::ObjectContent::Stub::SetContextLayer, &S::content),
      call(&v1::ObjectContent::Stub::ClearObjectContent, &S::content),
      call(&v1::Surface::Stub::SetWeights, &S::surface),
      call(&v1::Surface::Stub::SetUserMask, &S::surface),
      call(&v1::Surface::Stub::GetMap, &S::surface),
      call(&v1::Models::Stub::SetModelRegions, &S::models),
      call(&v1::Models::Stub::GetModelMesh, &S::models),
      call(&v1::Surface::Stub::SetViewers, &S::surface),
      call(&v1::Surface::Stub::GetViewers, &S::surface),
      call(&v1::Surface::Stub::GetTable, &S::surface),
  };
  return c;
}

// A 2 × 2 RGBA PNG's bytes (content of the element and layer seeds).
std::string tiny_png() {
  cv::Mat4b img(2, 2, cv::Vec4b(200, 120, 40, 255));
  std::vector<unsigned char> bytes;
  if (!cv::imencode(".png", img, bytes)) std::abort();
  return std::string(bytes.begin(), bytes.end());
}

void write_seed(const std::string& dir, size_t index, const google::protobuf::Message& m) {
  char name[64];
  std::snprintf(name, sizeof name, "/%02zu_%s", index, m.GetDescriptor()->name().c_str());
  std::string bytes(1, static_cast<char>(index));
  bytes += m.SerializeAsString();
  FILE* f = std::fopen((dir + name).c_str(), "wb");
  if (!f) std::abort();
  std::fwrite(bytes.data(), 1, bytes.size(), f);
  std::fclose(f);
}

void write_seeds(const std::string& dir) {
  const char* box =
      "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 12\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n0.06 0 0\n0.06 0.06 0\n0 0.06 0\n0 0 0.06\n0.06 0 0.06\n0.06 0.06 0.06\n0 0.06 0.06\n"
      "3 0 2 1\n3 0 3 2\n3 4 5 6\n3 4 6 7\n3 0 1 5\n3 0 5 4\n3 1 2 6\n3 1 6 5\n3 2 3 7\n3 2 7 6\n3 3 0 4\n3 3 4 7\n";
  v1::RegisterModelRequest reg;
  reg.set_name("box");
  reg.set_mesh_data(box);
  reg.set_format("ply");
  reg.set_unit(v1::METRE);
  reg.set_regions_json(R"({"format_version": 1, "unit": "m", "regions": [{"name": "top", "boxes": [{"min": [0, 0, 0.05], "max": [0.06, 0.06, 0.06]}]}]})");
  auto* r = reg.add_regions();
  r->set_name("side");
  r->add_triangles(2);
  write_seed(dir, 0, reg);
  write_seed(dir, 1, v1::ListModelsRequest());
  write_seed(dir, 2, v1::GetStatusRequest());
  v1::SetObjectPoseRequest pose;
  pose.set_name("car");
  pose.mutable_t_table_object()->mutable_translation()->set_x(0.1);
  pose.mutable_t_table_object()->mutable_rotation()->set_w(1);
  write_seed(dir, 3, pose);
  v1::SetHandPoseRequest hand;
  hand.set_name("right");
  hand.set_present(true);
  hand.mutable_fingertip()->set_z(0.01);
  hand.mutable_finger_direction()->set_x(1);
  hand.mutable_shoulder()->set_y(-0.6);
  hand.mutable_shoulder()->set_z(0.4);
  write_seed(dir, 4, hand);
  write_seed(dir, 5, v1::ClearOverridesRequest());
  write_seed(dir, 6, v1::GetSimStateRequest());
  v1::PutElementRequest put;
  auto* e = put.mutable_element();
  e->set_element_id("photo-1");
  e->mutable_content()->set_encoding(v1::Image::PNG);
  e->mutable_content()->set_data(tiny_png());
  e->mutable_size()->set_x(0.1);
  e->mutable_size()->set_y(0.08);
  e->mutable_anchor()->mutable_table_point()->set_x(0.2);
  e->mutable_constraints()->set_max_distance(0.3);
  e->mutable_constraints()->set_min_scale(0.5);
  write_seed(dir, 7, put);
  v1::UpdateElementRequest upd;
  *upd.mutable_element() = put.element();
  upd.add_fields("size");
  write_seed(dir, 8, upd);
  v1::MoveElementRequest mv;
  mv.set_element_id("photo-1");
  mv.mutable_anchor()->mutable_object_point()->set_object_id(3);
  write_seed(dir, 9, mv);
  v1::RemoveElementRequest rm;
  rm.set_element_id("photo-1");
  write_seed(dir, 10, rm);
  write_seed(dir, 11, v1::GetLayoutRequest());
  v1::SetObjectTextureRequest tex;
  tex.set_model_id(1);
  tex.mutable_uv_image()->set_encoding(v1::Image::RAW_RGBA8);
  tex.mutable_uv_image()->set_width(1);
  tex.mutable_uv_image()->set_height(1);
  tex.mutable_uv_image()->set_data(std::string(4, '\x7f'));
  write_seed(dir, 12, tex);
  v1::SetContextLayerRequest layer;
  layer.set_object_id(1);
  layer.mutable_image()->set_encoding(v1::Image::PNG);
  layer.mutable_image()->set_data(tiny_png());
  layer.set_metres_per_pixel(0.01);
  write_seed(dir, 13, layer);
  v1::ClearObjectContentRequest clear;
  clear.set_object_id(1);
  write_seed(dir, 14, clear);
  v1::SetWeightsRequest w;
  w.mutable_weights()->set_colour_edges(1);
  w.mutable_weights()->set_darkness(0.5);
  write_seed(dir, 15, w);
  v1::SetUserMaskRequest mask;
  mask.mutable_mask()->set_encoding(v1::Image::RAW_GRAY8);
  mask.mutable_mask()->set_width(2);
  mask.mutable_mask()->set_height(1);
  mask.mutable_mask()->set_data(std::string("\x00\xff", 2));
  write_seed(dir, 16, mask);
  write_seed(dir, 17, v1::GetMapRequest());
  v1::SetModelRegionsRequest regions;
  regions.set_name("car");
  regions.set_regions_json(R"({"format_version": 1, "regions": [{"name": "roof", "triangles": [0, 1]}]})");
  regions.add_regions()->set_name("side");
  regions.mutable_regions(0)->add_samples(3);
  write_seed(dir, 18, regions);
  v1::GetModelMeshRequest mesh;
  mesh.set_name("car");
  write_seed(dir, 19, mesh);
  v1::SetViewersRequest viewers;
  v1::Viewer* v = viewers.add_viewers();
  v->set_name("south");
  v->mutable_eye_table()->set_y(-0.75);
  v->mutable_eye_table()->set_z(0.45);
  write_seed(dir, 20, viewers);
  write_seed(dir, 21, v1::GetViewersRequest());
  write_seed(dir, 22, v1::GetTableRequest());
}

// The server the inputs meet, the next one (built on another thread meanwhile) and the one
// before (shut down on another thread). Made once and never destroyed: the process ends with
// libFuzzer's exit(), where a joinable std::thread's destructor would abort.
struct Servers {
  std::unique_ptr<Served> current;
  std::future<std::unique_ptr<Served>> next;
  std::thread retiring;

  Servers() : current(std::make_unique<Served>()), next(build()) {}
  static std::future<std::unique_ptr<Served>> build() {
    return std::async(std::launch::async, [] { return std::make_unique<Served>(); });
  }
  // Swaps in the next server when it is ready (true); until then the current one goes on serving.
  bool replace() {
    if (next.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return false;
    if (retiring.joinable()) retiring.join();  // the one before the current: long shut down by now
    retiring = std::thread([old = std::move(current)]() mutable { old.reset(); });
    current = next.get();
    next = build();
    return true;
  }
};
Servers* servers = nullptr;

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (const char* dir = std::getenv("FLOWPUT_FUZZ_WRITE_SEEDS")) {
    write_seeds(dir);
    std::exit(0);
  }
  servers = new Servers();  // reachable from a global to the end: not a leak
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static size_t runs = 0;
  if (size == 0) return 0;
  if (++runs >= 500 && servers->replace()) runs = 0;
  Served& served = *servers->current;
  const std::vector<Call>& c = calls();
  const size_t which = data[0] % c.size();
  bool parsed = false;
  const grpc::Status st = c[which](served, fuzz::as_text(data + 1, size - 1), parsed);
  if (parsed && (st.error_code() == grpc::StatusCode::INTERNAL || st.error_code() == grpc::StatusCode::UNKNOWN ||
                 st.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED)) {
    std::fprintf(stderr, "fuzz_grpc: RPC %zu answered %d: %s\n", which, static_cast<int>(st.error_code()), st.error_message().c_str());
    std::abort();
  }
  return 0;
}
