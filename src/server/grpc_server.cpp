#include "server/grpc_server.hpp"

#include <grpcpp/grpcpp.h>

#include <cmath>
#include <list>

#include "core/error.hpp"
#include "flowput/v1/content.grpc.pb.h"
#include "flowput/v1/elements.grpc.pb.h"
#include "flowput/v1/events.grpc.pb.h"
#include "flowput/v1/models.grpc.pb.h"
#include "flowput/v1/simulation.grpc.pb.h"
#include "flowput/v1/status.grpc.pb.h"
#include "flowput/v1/surface.grpc.pb.h"
#include "sensor/sim_source.hpp"
#include "server/proto_convert.hpp"
#include "server/request_error.hpp"

namespace flowput::server {

namespace v1 = ::flowput::v1;
using grpc::ServerContext;
using grpc::Status;
using grpc::StatusCode;

bool is_loopback(const std::string& listen) {
  std::string host = listen.substr(0, listen.rfind(':'));
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

std::vector<std::string> not_served_rpcs() {
  const std::string layout = "the layout module (element placement) is not in this server yet";
  const std::string render = "the render and layout modules (projection onto objects, context layers) are not in this server yet";
  const std::string surface = "the surface module (projectability map) is not in this server yet";
  return {"Elements/PutElement: " + layout,
          "Elements/UpdateElement: " + layout,
          "Elements/MoveElement: " + layout,
          "Elements/RemoveElement: " + layout,
          "Elements/GetLayout: " + layout,
          "ObjectContent/SetObjectTexture: " + render,
          "ObjectContent/SetContextLayer: " + render,
          "ObjectContent/ClearObjectContent: " + render,
          "Surface/SetWeights: " + surface,
          "Surface/SetUserMask: " + surface,
          "Surface/GetMap: " + surface};
}

namespace {

Status unimplemented(const std::string& rpc) {
  for (const std::string& s : not_served_rpcs())
    if (s.rfind(rpc + ":", 0) == 0) return Status(StatusCode::UNIMPLEMENTED, "not yet served: " + s);
  return Status(StatusCode::UNIMPLEMENTED, rpc + " is not served");
}

Status to_status(const RequestError& e) {
  using C = RequestError::Code;
  switch (e.code()) {
    case C::invalid_argument: return Status(StatusCode::INVALID_ARGUMENT, e.what());
    case C::not_found: return Status(StatusCode::NOT_FOUND, e.what());
    case C::already_exists: return Status(StatusCode::ALREADY_EXISTS, e.what());
    case C::failed_precondition: return Status(StatusCode::FAILED_PRECONDITION, e.what());
    case C::unimplemented: return Status(StatusCode::UNIMPLEMENTED, e.what());
    case C::resource_exhausted: return Status(StatusCode::RESOURCE_EXHAUSTED, e.what());
    case C::internal: return Status(StatusCode::INTERNAL, e.what());
  }
  return Status(StatusCode::UNKNOWN, e.what());
}

// Runs a handler body: the token check first, RequestError → its status, anything else INTERNAL.
template <typename F>
Status guarded(const std::string& token, ServerContext* ctx, F&& body) {
  if (!token.empty()) {
    const auto& md = ctx->client_metadata();
    const auto it = md.find("authorization");
    const std::string want = "Bearer " + token;
    bool ok = it != md.end() && it->second.size() == want.size();
    if (ok) {
      unsigned diff = 0;  // constant time in the token's length
      for (size_t i = 0; i < want.size(); ++i) diff |= static_cast<unsigned>(it->second.data()[i] ^ want[i]);
      ok = diff == 0;
    }
    if (!ok) return Status(StatusCode::UNAUTHENTICATED, "this server needs a token: metadata \"authorization: Bearer <token>\"");
  }
  try {
    return body();
  } catch (const RequestError& e) {
    return to_status(e);
  } catch (const InputError& e) {
    return Status(StatusCode::INVALID_ARGUMENT, e.what());
  } catch (const std::exception& e) {
    return Status(StatusCode::INTERNAL, e.what());
  }
}

class ModelsService final : public v1::Models::Service {
 public:
  ModelsService(Runtime& rt, std::string token) : rt_(rt), token_(std::move(token)) {}
  Status RegisterModel(ServerContext* ctx, const v1::RegisterModelRequest* req, v1::RegisterModelResponse* resp) override {
    return guarded(token_, ctx, [&] {
      ModelRequest r;
      r.name = req->name();
      r.mesh_data = req->mesh_data();
      r.mesh_path = req->mesh_path();
      r.format = req->format();
      r.unit = unit_name(req->unit());
      r.symmetric = req->symmetric();
      r.regions_json = req->regions_json();
      for (int i = 0; i < req->regions_size(); ++i)
        r.regions.push_back(from_proto(req->regions(i), "model '" + r.name + "': regions[" + std::to_string(i) + "]"));
      *resp->mutable_model() = to_proto(rt_.register_model(r));
      return Status::OK;
    });
  }
  Status ListModels(ServerContext* ctx, const v1::ListModelsRequest*, v1::ListModelsResponse* resp) override {
    return guarded(token_, ctx, [&] {
      for (const ModelInfo& m : rt_.models()) *resp->add_models() = to_proto(m);
      return Status::OK;
    });
  }

 private:
  Runtime& rt_;
  std::string token_;
};

// Streams still blocked in a write after their subscriber was dropped get cancelled (a client
// that stopped reading altogether would otherwise hold its handler thread forever).
struct StreamWatch {
  std::mutex mutex;
  struct Entry {
    ServerContext* ctx;
    std::shared_ptr<Subscription> sub;
    std::optional<std::chrono::steady_clock::time_point> dropped_at;
  };
  std::list<Entry> entries;
};

class EventsService final : public v1::Events::Service {
 public:
  EventsService(Runtime& rt, std::string token, StreamWatch& watch) : rt_(rt), token_(std::move(token)), watch_(watch) {}
  Status Subscribe(ServerContext* ctx, const v1::SubscribeRequest* req, grpc::ServerWriter<v1::Event>* writer) override {
    return guarded(token_, ctx, [&]() -> Status {
      if (!req->objects() && !req->touches()) return Status(StatusCode::INVALID_ARGUMENT, "subscribe to something: set objects, touches or both");
      const auto sub = rt_.subscribe(req->initial_state());
      std::list<StreamWatch::Entry>::iterator entry;
      {
        std::lock_guard lock(watch_.mutex);
        entry = watch_.entries.insert(watch_.entries.end(), {ctx, sub, std::nullopt});
      }
      const Status st = stream(ctx, *sub, writer, req->objects(), req->touches());
      rt_.unsubscribe(sub);
      std::lock_guard lock(watch_.mutex);
      watch_.entries.erase(entry);
      return st;
    });
  }

 private:
  // The events of the kinds asked for (the bus carries all; a subscriber's queue holds them all).
  Status stream(ServerContext* ctx, Subscription& sub, grpc::ServerWriter<v1::Event>* writer, bool objects, bool touches) {
    std::vector<Event> batch;
    v1::Event msg;
    while (true) {
      if (ctx->IsCancelled()) return Status(StatusCode::CANCELLED, "the client went away");
      batch.clear();
      const Subscription::State st = sub.wait(batch, std::chrono::milliseconds(100));
      for (const Event& e : batch) {
        if (!(is_touch(e.kind) ? touches : objects)) continue;
        to_proto(e, msg);
        // (WriteOptions::set_buffer_hint for all but the last of a batch left the batch unsent
        // in gRPC 1.51 here; one Write per event it is.)
        if (!writer->Write(msg)) return Status(StatusCode::CANCELLED, "the client went away");
      }
      if (st == Subscription::State::dropped) return Status(StatusCode::RESOURCE_EXHAUSTED, sub.reason());
      if (st == Subscription::State::closed) return Status(StatusCode::UNAVAILABLE, sub.reason());
    }
  }
  Runtime& rt_;
  std::string token_;
  StreamWatch& watch_;
};

class StatusService final : public v1::Status::Service {
 public:
  StatusService(Runtime& rt, std::string token) : rt_(rt), token_(std::move(token)) {}
  Status GetStatus(ServerContext* ctx, const v1::GetStatusRequest*, v1::GetStatusResponse* resp) override {
    return guarded(token_, ctx, [&] {
      to_proto(rt_.status(), *resp);
      for (const std::string& s : not_served_rpcs()) resp->add_not_served(s);
      return Status::OK;
    });
  }
  Status RestartSource(ServerContext* ctx, const v1::RestartSourceRequest*, v1::RestartSourceResponse* resp) override {
    return guarded(token_, ctx, [&] {
      rt_.restart_source();
      v1::GetStatusResponse s;
      to_proto(rt_.status(), s);
      *resp->mutable_source() = s.source();
      return Status::OK;
    });
  }

 private:
  Runtime& rt_;
  std::string token_;
};

class SimulationService final : public v1::Simulation::Service {
 public:
  SimulationService(Runtime& rt, std::string token) : rt_(rt), token_(std::move(token)) {}
  Status SetObjectPose(ServerContext* ctx, const v1::SetObjectPoseRequest* req, v1::SimState* resp) override {
    return guarded(token_, ctx, [&] {
      sensor::SimSource& sim = need_sim();
      const size_t k = index_of([&] { return sim.object_index(req->name()); });
      if (!req->has_t_table_object()) throw RequestError(RequestError::Code::invalid_argument, "T_table_object is missing");
      const Pose T = from_proto(req->t_table_object(), "T_table_object");
      if (T.translation().norm() > 10) throw RequestError(RequestError::Code::invalid_argument, "T_table_object: translation beyond 10 m");
      sim.set_object_pose(k, T);
      sim_state(sim, *resp);
      return Status::OK;
    });
  }
  Status SetHandPose(ServerContext* ctx, const v1::SetHandPoseRequest* req, v1::SimState* resp) override {
    return guarded(token_, ctx, [&] {
      sensor::SimSource& sim = need_sim();
      const size_t h = index_of([&] { return sim.hand_index(req->name()); });
      if (!req->present()) {
        sim.set_hand_pose(h, std::nullopt);
      } else {
        sim::HandPose p;
        p.fingertip = from_proto(req->fingertip(), "fingertip");
        p.shoulder = from_proto(req->shoulder(), "shoulder");
        const Eigen::Vector3f d = from_proto(req->finger_direction(), "finger_direction");
        if (d.norm() < 1e-6f) throw RequestError(RequestError::Code::invalid_argument, "finger_direction is zero");
        p.finger_dir = d.normalized();
        if (p.fingertip.norm() > 10 || p.shoulder.norm() > 10)
          throw RequestError(RequestError::Code::invalid_argument, "fingertip and shoulder must be within 10 m of the table's centre");
        sim.set_hand_pose(h, p);
      }
      sim_state(sim, *resp);
      return Status::OK;
    });
  }
  Status ClearOverrides(ServerContext* ctx, const v1::ClearOverridesRequest*, v1::SimState* resp) override {
    return guarded(token_, ctx, [&] {
      sensor::SimSource& sim = need_sim();
      sim.clear_overrides();
      sim_state(sim, *resp);
      return Status::OK;
    });
  }
  Status GetSimState(ServerContext* ctx, const v1::GetSimStateRequest*, v1::SimState* resp) override {
    return guarded(token_, ctx, [&] {
      sim_state(need_sim(), *resp);
      return Status::OK;
    });
  }

 private:
  sensor::SimSource& need_sim() {
    if (!rt_.sim_source())
      throw RequestError(RequestError::Code::failed_precondition,
                         "the source is " + rt_.status().source.description + ", not a simulation: the Simulation service needs --source sim:SCENARIO");
    return *rt_.sim_source();
  }
  template <typename F>
  static size_t index_of(F&& f) {
    try {
      return f();
    } catch (const InputError& e) {
      throw RequestError(RequestError::Code::not_found, e.what());
    }
  }
  static void sim_state(const sensor::SimSource& sim, v1::SimState& out) {
    const BopFrame truth = sim.last_frame_truth();
    const sim::SceneOverrides ov = sim.overrides();
    const sim::SceneState st = sim.simulator().state_at(truth.timestamp_s, ov);
    out.set_time_s(truth.timestamp_s);
    const auto& sc = sim.simulator().scenario();
    for (size_t k = 0; k < sc.objects.size(); ++k) {
      v1::SimObject* o = out.add_objects();
      o->set_name(sc.objects[k].name);
      to_proto(st.T_table_object[k], *o->mutable_t_table_object());
      o->set_overridden(ov.T_table_object.count(k) > 0);
    }
    for (size_t h = 0; h < sc.hands.size(); ++h) {
      v1::SimHand* o = out.add_hands();
      o->set_name(sc.hands[h].name);
      o->set_present(st.hands[h].has_value());
      if (st.hands[h]) {
        to_proto(st.hands[h]->fingertip, *o->mutable_fingertip());
        to_proto(st.hands[h]->finger_dir, *o->mutable_finger_direction());
        to_proto(st.hands[h]->shoulder, *o->mutable_shoulder());
      }
      o->set_overridden(ov.hands.count(h) > 0);
    }
  }
  Runtime& rt_;
  std::string token_;
};

// The services whose modules are not in yet: they say so instead of pretending.
class ElementsService final : public v1::Elements::Service {
 public:
  explicit ElementsService(std::string token) : token_(std::move(token)) {}
  Status PutElement(ServerContext* c, const v1::PutElementRequest*, v1::ElementResponse*) override { return no(c, "Elements/PutElement"); }
  Status UpdateElement(ServerContext* c, const v1::UpdateElementRequest*, v1::ElementResponse*) override { return no(c, "Elements/UpdateElement"); }
  Status MoveElement(ServerContext* c, const v1::MoveElementRequest*, v1::ElementResponse*) override { return no(c, "Elements/MoveElement"); }
  Status RemoveElement(ServerContext* c, const v1::RemoveElementRequest*, v1::ElementResponse*) override { return no(c, "Elements/RemoveElement"); }
  Status GetLayout(ServerContext* c, const v1::GetLayoutRequest*, v1::GetLayoutResponse*) override { return no(c, "Elements/GetLayout"); }

 private:
  Status no(ServerContext* c, const std::string& rpc) { return guarded(token_, c, [&] { return unimplemented(rpc); }); }
  std::string token_;
};

class ObjectContentService final : public v1::ObjectContent::Service {
 public:
  explicit ObjectContentService(std::string token) : token_(std::move(token)) {}
  Status SetObjectTexture(ServerContext* c, const v1::SetObjectTextureRequest*, v1::ObjectContentResponse*) override {
    return no(c, "ObjectContent/SetObjectTexture");
  }
  Status SetContextLayer(ServerContext* c, const v1::SetContextLayerRequest*, v1::ObjectContentResponse*) override {
    return no(c, "ObjectContent/SetContextLayer");
  }
  Status ClearObjectContent(ServerContext* c, const v1::ClearObjectContentRequest*, v1::ObjectContentResponse*) override {
    return no(c, "ObjectContent/ClearObjectContent");
  }

 private:
  Status no(ServerContext* c, const std::string& rpc) { return guarded(token_, c, [&] { return unimplemented(rpc); }); }
  std::string token_;
};

class SurfaceService final : public v1::Surface::Service {
 public:
  explicit SurfaceService(std::string token) : token_(std::move(token)) {}
  Status SetWeights(ServerContext* c, const v1::SetWeightsRequest*, v1::SurfaceResponse*) override { return no(c, "Surface/SetWeights"); }
  Status SetUserMask(ServerContext* c, const v1::SetUserMaskRequest*, v1::SurfaceResponse*) override { return no(c, "Surface/SetUserMask"); }
  Status GetMap(ServerContext* c, const v1::GetMapRequest*, v1::GetMapResponse*) override { return no(c, "Surface/GetMap"); }

 private:
  Status no(ServerContext* c, const std::string& rpc) { return guarded(token_, c, [&] { return unimplemented(rpc); }); }
  std::string token_;
};

}  // namespace

struct GrpcServer::Impl {
  Runtime& rt;
  GrpcServerConfig cfg;
  StreamWatch watch;
  ModelsService models;
  EventsService events;
  StatusService status;
  SimulationService simulation;
  ElementsService elements;
  ObjectContentService content;
  SurfaceService surface;
  std::unique_ptr<grpc::Server> server;
  int port = 0;
  std::mutex mutex;
  std::condition_variable cv;
  bool stopping = false;
  std::thread watchdog;

  Impl(Runtime& r, GrpcServerConfig c)
      : rt(r),
        cfg(std::move(c)),
        models(r, cfg.token),
        events(r, cfg.token, watch),
        status(r, cfg.token),
        simulation(r, cfg.token),
        elements(cfg.token),
        content(cfg.token),
        surface(cfg.token) {}

  void watch_streams() {
    std::unique_lock lock(mutex);
    while (!stopping) {
      cv.wait_for(lock, std::chrono::milliseconds(250));
      const auto now = std::chrono::steady_clock::now();
      std::lock_guard wl(watch.mutex);
      for (auto& e : watch.entries) {
        if (e.sub->state() != Subscription::State::dropped) continue;
        if (!e.dropped_at) e.dropped_at = now;
        else if (now - *e.dropped_at > std::chrono::duration<double>(cfg.cancel_dropped_after_s)) e.ctx->TryCancel();
      }
    }
  }
};

GrpcServer::GrpcServer(Runtime& runtime, GrpcServerConfig cfg) {
  if (!is_loopback(cfg.listen) && cfg.token.empty())
    throw InputError("--listen " + cfg.listen, "listening beyond this machine needs a token (--token T) that every call must carry");
  impl_ = std::make_unique<Impl>(runtime, std::move(cfg));
  grpc::ServerBuilder b;
  b.AddListeningPort(impl_->cfg.listen, grpc::InsecureServerCredentials(), &impl_->port);
  b.SetMaxReceiveMessageSize(static_cast<int>(impl_->cfg.max_message_bytes));
  b.RegisterService(&impl_->models);
  b.RegisterService(&impl_->events);
  b.RegisterService(&impl_->status);
  b.RegisterService(&impl_->simulation);
  b.RegisterService(&impl_->elements);
  b.RegisterService(&impl_->content);
  b.RegisterService(&impl_->surface);
  impl_->server = b.BuildAndStart();
  if (!impl_->server || impl_->port == 0)
    throw InputError("--listen " + impl_->cfg.listen, "cannot listen there (address in use, or not an address of this machine)");
  impl_->watchdog = std::thread([this] { impl_->watch_streams(); });
}

GrpcServer::~GrpcServer() { shutdown(); }

int GrpcServer::port() const { return impl_->port; }

std::string GrpcServer::address() const {
  const std::string& l = impl_->cfg.listen;
  return l.substr(0, l.rfind(':')) + ":" + std::to_string(impl_->port);
}

void GrpcServer::shutdown() {
  if (!impl_) return;
  {
    std::lock_guard lock(impl_->mutex);
    if (impl_->stopping) return;
    impl_->stopping = true;
  }
  impl_->cv.notify_all();
  impl_->watchdog.join();
  // Streams end when their subscription closes; calls still running after the deadline are cancelled.
  impl_->rt.bus().close_all("the server is shutting down");
  impl_->server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(1));
}

void GrpcServer::wait() {
  if (impl_ && impl_->server) impl_->server->Wait();
}

}  // namespace flowput::server
