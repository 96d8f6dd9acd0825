#include "server/client.hpp"

#include <grpcpp/grpcpp.h>

#include <opencv2/imgcodecs.hpp>

#include <condition_variable>
#include <mutex>

#include "flowput/v1/content.grpc.pb.h"
#include "flowput/v1/elements.grpc.pb.h"
#include "flowput/v1/events.grpc.pb.h"
#include "flowput/v1/models.grpc.pb.h"
#include "flowput/v1/simulation.grpc.pb.h"
#include "flowput/v1/status.grpc.pb.h"
#include "flowput/v1/surface.grpc.pb.h"
#include "server/proto_convert.hpp"
#include "server/scene_convert.hpp"

namespace flowput::server {

namespace v1 = ::flowput::v1;

namespace {

const char* code_name(grpc::StatusCode c) {
  switch (c) {
    case grpc::OK: return "OK";
    case grpc::CANCELLED: return "CANCELLED";
    case grpc::UNKNOWN: return "UNKNOWN";
    case grpc::INVALID_ARGUMENT: return "INVALID_ARGUMENT";
    case grpc::DEADLINE_EXCEEDED: return "DEADLINE_EXCEEDED";
    case grpc::NOT_FOUND: return "NOT_FOUND";
    case grpc::ALREADY_EXISTS: return "ALREADY_EXISTS";
    case grpc::PERMISSION_DENIED: return "PERMISSION_DENIED";
    case grpc::RESOURCE_EXHAUSTED: return "RESOURCE_EXHAUSTED";
    case grpc::FAILED_PRECONDITION: return "FAILED_PRECONDITION";
    case grpc::ABORTED: return "ABORTED";
    case grpc::OUT_OF_RANGE: return "OUT_OF_RANGE";
    case grpc::UNIMPLEMENTED: return "UNIMPLEMENTED";
    case grpc::INTERNAL: return "INTERNAL";
    case grpc::UNAVAILABLE: return "UNAVAILABLE";
    case grpc::DATA_LOSS: return "DATA_LOSS";
    case grpc::UNAUTHENTICATED: return "UNAUTHENTICATED";
    default: return "?";
  }
}

ClientError error_of(const grpc::Status& s) { return ClientError(s.error_code(), code_name(s.error_code()), s.error_message()); }

v1::LengthUnit unit_of(const std::string& unit) {
  if (unit != "m" && unit != "cm" && unit != "mm" && unit != "inch")
    throw ClientError(grpc::INVALID_ARGUMENT, "INVALID_ARGUMENT", "unit must be m, cm, mm or inch, got '" + unit + "'");
  return unit_enum(unit);
}

void check(const grpc::Status& s) {
  if (!s.ok()) throw error_of(s);
}

class GrpcEventStream final : public EventStream {
 public:
  GrpcEventStream(v1::Events::Stub& stub, const std::string& token, bool initial_state, bool objects, bool touches, bool layout) {
    if (!token.empty()) ctx_.AddMetadata("authorization", "Bearer " + token);
    v1::SubscribeRequest req;
    req.set_objects(objects);
    req.set_touches(touches);
    req.set_layout(layout);
    req.set_initial_state(initial_state);
    reader_ = stub.SubscribeBatches(&ctx_, req);  // several events of a frame in one message
  }
  ~GrpcEventStream() override {
    if (!finished_) {
      ctx_.TryCancel();
      v1::EventBatch drain;
      while (reader_->Read(&drain)) {
      }
      reader_->Finish();
    }
  }
  bool next(Event& out) override {
    if (next_ < msg_.events_size()) {
      out = from_proto(msg_.events(next_++));
      return true;
    }
    if (finished_) return false;
    while (reader_->Read(&msg_)) {
      next_ = 0;
      if (msg_.events_size() == 0) continue;  // the server never sends an empty batch; tolerate one
      out = from_proto(msg_.events(next_++));
      return true;
    }
    const grpc::Status s = reader_->Finish();
    finished_ = true;
    if (!s.ok()) error_ = error_of(s);
    return false;
  }
  void cancel() override { ctx_.TryCancel(); }
  std::optional<ClientError> error() override { return error_; }

 private:
  grpc::ClientContext ctx_;
  std::unique_ptr<grpc::ClientReader<v1::EventBatch>> reader_;
  v1::EventBatch msg_;  // the batch being handed out, event by event
  int next_ = 0;
  bool finished_ = false;
  std::optional<ClientError> error_;
};

// EventCallbackStream: SubscribeBatches read by a ClientReadReactor. The first read is started
// before the call, each OnReadDone hands the batch's events to the handler and starts the next
// read; OnDone (the last reaction) records the status and wakes wait().
class CallbackEventStream final : public EventCallbackStream, public grpc::ClientReadReactor<v1::EventBatch> {
 public:
  CallbackEventStream(v1::Events::Stub& stub, const std::string& token, EventHandler handler, bool initial_state, bool objects, bool touches,
                      bool layout)
      : handler_(std::move(handler)) {
    if (!token.empty()) ctx_.AddMetadata("authorization", "Bearer " + token);
    req_.set_objects(objects);
    req_.set_touches(touches);
    req_.set_layout(layout);
    req_.set_initial_state(initial_state);
    stub.async()->SubscribeBatches(&ctx_, &req_, this);
    StartRead(&msg_);
    StartCall();
  }
  ~CallbackEventStream() override {
    ctx_.TryCancel();
    std::unique_lock lock(mutex_);
    cv_.wait(lock, [&] { return done_; });
  }
  void cancel() override { ctx_.TryCancel(); }
  bool wait(std::chrono::milliseconds timeout) override {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, timeout, [&] { return done_; });
  }
  std::optional<ClientError> error() override {
    std::lock_guard lock(mutex_);
    return error_;
  }

  void OnReadDone(bool ok) override {
    if (!ok) return;  // the stream ended: OnDone follows
    try {
      for (const v1::Event& e : msg_.events()) handler_(from_proto(e));
    } catch (const std::exception& e) {
      {
        std::lock_guard lock(mutex_);
        handler_error_ = ClientError(grpc::UNKNOWN, "UNKNOWN", std::string("the event handler threw: ") + e.what());
      }
      ctx_.TryCancel();  // no more reads: OnDone follows
      return;
    }
    StartRead(&msg_);
  }
  void OnDone(const grpc::Status& s) override {
    std::lock_guard lock(mutex_);
    if (handler_error_) error_ = handler_error_;
    else if (!s.ok()) error_ = error_of(s);
    done_ = true;
    cv_.notify_all();  // under the lock: the destructor may free this as soon as it sees done_
  }

 private:
  EventHandler handler_;
  grpc::ClientContext ctx_;
  v1::SubscribeRequest req_;
  v1::EventBatch msg_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool done_ = false;
  std::optional<ClientError> error_, handler_error_;
};

}  // namespace

struct Client::Impl {
  ClientOptions opt;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::Models::Stub> models;
  std::unique_ptr<v1::Events::Stub> events;
  std::unique_ptr<v1::Status::Stub> status;
  std::unique_ptr<v1::Simulation::Stub> simulation;
  std::unique_ptr<v1::Elements::Stub> elements;
  std::unique_ptr<v1::Surface::Stub> surface;
  std::unique_ptr<v1::ObjectContent::Stub> content;

  void prepare(grpc::ClientContext& ctx) const {
    if (!opt.token.empty()) ctx.AddMetadata("authorization", "Bearer " + opt.token);
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::duration<double>(opt.timeout_s)));
  }
};

Client::Client(ClientOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->opt = std::move(options);
  grpc::ChannelArguments args;
  args.SetMaxSendMessageSize(80 << 20);
  impl_->channel = grpc::CreateCustomChannel(impl_->opt.address, grpc::InsecureChannelCredentials(), args);
  impl_->models = v1::Models::NewStub(impl_->channel);
  impl_->events = v1::Events::NewStub(impl_->channel);
  impl_->status = v1::Status::NewStub(impl_->channel);
  impl_->simulation = v1::Simulation::NewStub(impl_->channel);
  impl_->elements = v1::Elements::NewStub(impl_->channel);
  impl_->surface = v1::Surface::NewStub(impl_->channel);
  impl_->content = v1::ObjectContent::NewStub(impl_->channel);
}

Client::~Client() = default;

ModelInfo Client::register_model_file(const std::string& name, const std::string& path, const std::string& unit, bool symmetric,
                                      const std::string& regions_json) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::RegisterModelRequest req;
  req.set_name(name);
  req.set_mesh_path(path);
  req.set_unit(unit_of(unit));
  req.set_symmetric(symmetric);
  req.set_regions_json(regions_json);
  v1::RegisterModelResponse resp;
  check(impl_->models->RegisterModel(&ctx, req, &resp));
  return from_proto(resp.model());
}

ModelInfo Client::register_model_bytes(const std::string& name, const std::string& bytes, const std::string& format, const std::string& unit,
                                       bool symmetric, const std::string& regions_json) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::RegisterModelRequest req;
  req.set_name(name);
  req.set_mesh_data(bytes);
  req.set_format(format);
  req.set_unit(unit_of(unit));
  req.set_symmetric(symmetric);
  req.set_regions_json(regions_json);
  v1::RegisterModelResponse resp;
  check(impl_->models->RegisterModel(&ctx, req, &resp));
  return from_proto(resp.model());
}

ModelInfo Client::set_model_regions(const std::string& name, const std::string& regions_json) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::SetModelRegionsRequest req;
  req.set_name(name);
  req.set_regions_json(regions_json);
  v1::SetModelRegionsResponse resp;
  check(impl_->models->SetModelRegions(&ctx, req, &resp));
  return from_proto(resp.model());
}

std::vector<ModelInfo> Client::list_models() {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::ListModelsResponse resp;
  check(impl_->models->ListModels(&ctx, v1::ListModelsRequest(), &resp));
  std::vector<ModelInfo> out;
  for (const auto& m : resp.models()) out.push_back(from_proto(m));
  return out;
}

std::unique_ptr<EventStream> Client::subscribe(bool initial_state, bool objects, bool touches, bool layout) {
  return std::make_unique<GrpcEventStream>(*impl_->events, impl_->opt.token, initial_state, objects, touches, layout);
}

std::unique_ptr<EventCallbackStream> Client::subscribe_callback(EventHandler on_event, bool initial_state, bool objects, bool touches, bool layout) {
  if (!on_event) throw ClientError(grpc::INVALID_ARGUMENT, "INVALID_ARGUMENT", "subscribe_callback: the event handler is empty");
  return std::make_unique<CallbackEventStream>(*impl_->events, impl_->opt.token, std::move(on_event), initial_state, objects, touches, layout);
}

RuntimeStatus Client::status() {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::GetStatusResponse resp;
  check(impl_->status->GetStatus(&ctx, v1::GetStatusRequest(), &resp));
  return from_proto(resp);
}

std::vector<std::string> Client::not_served() {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::GetStatusResponse resp;
  check(impl_->status->GetStatus(&ctx, v1::GetStatusRequest(), &resp));
  return {resp.not_served().begin(), resp.not_served().end()};
}

void Client::restart_source() {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::RestartSourceResponse resp;
  check(impl_->status->RestartSource(&ctx, v1::RestartSourceRequest(), &resp));
}

void Client::set_object_pose(const std::string& object, const Pose& T) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::SetObjectPoseRequest req;
  req.set_name(object);
  to_proto(T, *req.mutable_t_table_object());
  v1::SimState resp;
  check(impl_->simulation->SetObjectPose(&ctx, req, &resp));
}

void Client::set_hand_pose(const std::string& hand, const std::optional<sim::HandPose>& pose) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::SetHandPoseRequest req;
  req.set_name(hand);
  req.set_present(pose.has_value());
  if (pose) {
    to_proto(pose->fingertip, *req.mutable_fingertip());
    to_proto(pose->finger_dir, *req.mutable_finger_direction());
    to_proto(pose->shoulder, *req.mutable_shoulder());
  }
  v1::SimState resp;
  check(impl_->simulation->SetHandPose(&ctx, req, &resp));
}

void Client::clear_overrides() {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::SimState resp;
  check(impl_->simulation->ClearOverrides(&ctx, v1::ClearOverridesRequest(), &resp));
}

// Elements, surface, content.

Placement Client::put_element(const ElementSpec& e) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::PutElementRequest req;
  to_proto(e, *req.mutable_element());
  v1::ElementResponse resp;
  check(impl_->elements->PutElement(&ctx, req, &resp));
  return from_proto(resp.placement());
}

Placement Client::update_element(const ElementSpec& e, const std::vector<std::string>& fields) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::UpdateElementRequest req;
  to_proto(e, *req.mutable_element());
  for (const std::string& f : fields) req.add_fields(f);
  v1::ElementResponse resp;
  check(impl_->elements->UpdateElement(&ctx, req, &resp));
  return from_proto(resp.placement());
}

Placement Client::move_element(const std::string& id, const ElementAnchor& anchor) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::MoveElementRequest req;
  req.set_element_id(id);
  to_proto(anchor, *req.mutable_anchor());
  v1::ElementResponse resp;
  check(impl_->elements->MoveElement(&ctx, req, &resp));
  return from_proto(resp.placement());
}

Placement Client::remove_element(const std::string& id) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::RemoveElementRequest req;
  req.set_element_id(id);
  v1::ElementResponse resp;
  check(impl_->elements->RemoveElement(&ctx, req, &resp));
  return from_proto(resp.placement());
}

LayoutReport Client::get_layout() {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::GetLayoutResponse resp;
  check(impl_->elements->GetLayout(&ctx, v1::GetLayoutRequest(), &resp));
  LayoutReport r;
  for (const auto& p : resp.placements()) r.placements.push_back(from_proto(p));
  r.updates = resp.layout_update();
  r.status = resp.status();
  return r;
}

void Client::set_weights(float colour_edges, float darkness, float depth_edges, float user_mask) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::SetWeightsRequest req;
  req.mutable_weights()->set_colour_edges(colour_edges);
  req.mutable_weights()->set_darkness(darkness);
  req.mutable_weights()->set_depth_edges(depth_edges);
  req.mutable_weights()->set_user_mask(user_mask);
  v1::SurfaceResponse resp;
  check(impl_->surface->SetWeights(&ctx, req, &resp));
}

void Client::set_user_mask(const cv::Mat1b& mask) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::SetUserMaskRequest req;
  if (!mask.empty()) {
    const cv::Mat1b m = mask.isContinuous() ? mask : mask.clone();
    v1::Image* img = req.mutable_mask();
    img->set_encoding(v1::Image::RAW_GRAY8);
    img->set_width(static_cast<std::uint32_t>(m.cols));
    img->set_height(static_cast<std::uint32_t>(m.rows));
    img->set_data(std::string(reinterpret_cast<const char*>(m.data), m.total()));
  }
  v1::SurfaceResponse resp;
  check(impl_->surface->SetUserMask(&ctx, req, &resp));
}

Client::Map Client::get_map() {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::GetMapRequest req;
  req.set_encoding(v1::Image::PNG);
  v1::GetMapResponse resp;
  check(impl_->surface->GetMap(&ctx, req, &resp));
  Map m;
  const std::string& d = resp.map().data();
  const cv::Mat buf(1, static_cast<int>(d.size()), CV_8U, const_cast<char*>(d.data()));
  m.P = cv::imdecode(buf, cv::IMREAD_GRAYSCALE);
  m.origin_table = Eigen::Vector2f(static_cast<float>(resp.origin_table().x()), static_cast<float>(resp.origin_table().y()));
  m.cell = static_cast<float>(resp.cell());
  return m;
}

void Client::set_object_texture(int object_id, int model_id, const render::RgbaImage& uv_image) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::SetObjectTextureRequest req;
  req.set_object_id(static_cast<std::uint32_t>(object_id));
  req.set_model_id(static_cast<std::uint32_t>(model_id));
  to_proto(png_message(uv_image), *req.mutable_uv_image());
  v1::ObjectContentResponse resp;
  check(impl_->content->SetObjectTexture(&ctx, req, &resp));
}

void Client::set_region_colours(int object_id, int model_id, const std::map<std::string, render::Rgba8>& colours) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::SetObjectTextureRequest req;
  req.set_object_id(static_cast<std::uint32_t>(object_id));
  req.set_model_id(static_cast<std::uint32_t>(model_id));
  v1::RegionColors* rc = req.mutable_region_colors();
  for (const auto& [region, c] : colours) {
    v1::RegionColor* x = rc->add_colors();
    x->set_region(region);
    x->set_rgba((static_cast<std::uint32_t>(c.r) << 24) | (static_cast<std::uint32_t>(c.g) << 16) | (static_cast<std::uint32_t>(c.b) << 8) | c.a);
  }
  v1::ObjectContentResponse resp;
  check(impl_->content->SetObjectTexture(&ctx, req, &resp));
}

void Client::set_context_layer(int object_id, const render::RgbaImage& image, double metres_per_pixel, double yaw) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::SetContextLayerRequest req;
  req.set_object_id(static_cast<std::uint32_t>(object_id));
  to_proto(png_message(image), *req.mutable_image());
  req.set_metres_per_pixel(metres_per_pixel);
  req.set_yaw(yaw);
  v1::ObjectContentResponse resp;
  check(impl_->content->SetContextLayer(&ctx, req, &resp));
}

void Client::clear_object_content(int object_id) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::ClearObjectContentRequest req;
  req.set_object_id(static_cast<std::uint32_t>(object_id));
  v1::ObjectContentResponse resp;
  check(impl_->content->ClearObjectContent(&ctx, req, &resp));
}

}  // namespace flowput::server
