#include "server/grpc_server.hpp"

#include <grpcpp/grpcpp.h>
#include <grpcpp/impl/rpc_service_method.h>
#include <grpcpp/support/method_handler.h>
#include <grpcpp/support/server_interceptor.h>
#include <google/protobuf/message.h>

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <atomic>
#include <climits>
#include <cmath>
#include <cstdio>
#include <deque>
#include <functional>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <thread>
#include <set>
#include <unordered_map>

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
#include "server/scene_convert.hpp"
#include "server/table_overlays.hpp"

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
  return {};
}

namespace {

void set_vec2(const Eigen::Vector2f& p, v1::Vec2& out) {
  out.set_x(p.x());
  out.set_y(p.y());
}

[[maybe_unused]] Status unimplemented(const std::string& rpc) {  // for RPCs whose module is not in (none today)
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

// The calls whose request is larger than the server's limit, each with its refusal: noted by
// RequestSizeInterceptor when the request arrives (before its handler runs), taken by guarded().
// One for the process: a call's context is unique among the calls alive in it.
class OversizedCalls {
 public:
  void note(const grpc::ServerContextBase* call, size_t bytes, size_t max) {
    std::lock_guard lock(mutex_);
    refusals_[call] = "the request is " + std::to_string(bytes) + " bytes, larger than the server's limit of " + std::to_string(max) +
                      " bytes (GrpcServerConfig::max_message_bytes)";
  }
  std::optional<std::string> take(const grpc::ServerContextBase* call) {
    std::lock_guard lock(mutex_);
    const auto it = refusals_.find(call);
    if (it == refusals_.end()) return std::nullopt;
    std::string r = std::move(it->second);
    refusals_.erase(it);
    return r;
  }

 private:
  std::mutex mutex_;
  std::unordered_map<const grpc::ServerContextBase*, std::string> refusals_;
};

OversizedCalls& oversized_calls() {
  static OversizedCalls calls;
  return calls;
}

// Measures every request as it arrives: one above max_bytes is counted (GetStatus
// requests_too_large) and noted for guarded() to refuse. (gRPC's transport refuses a request above its own limit before
// any of the server's code, interceptors included, sees it: that limit is set higher.)
class RequestSizeInterceptor final : public grpc::experimental::Interceptor {
 public:
  RequestSizeInterceptor(grpc::experimental::ServerRpcInfo* info, size_t max_bytes, std::atomic<std::uint64_t>& too_large)
      : info_(info), max_bytes_(max_bytes), too_large_(too_large) {}
  void Intercept(grpc::experimental::InterceptorBatchMethods* m) override {
    using Hook = grpc::experimental::InterceptionHookPoints;
    if (m->QueryInterceptionHookPoint(Hook::POST_RECV_MESSAGE) && m->GetRecvMessage()) {
      // Every method these services register takes a protobuf request; its size as parsed.
      const size_t bytes = static_cast<const google::protobuf::Message*>(m->GetRecvMessage())->ByteSizeLong();
      if (bytes > max_bytes_) {
        oversized_calls().note(info_->server_context(), bytes, max_bytes_);
        too_large_.fetch_add(1, std::memory_order_relaxed);
        noted_ = true;
      }
    }
    // A handler that did not go through guarded() leaves its note: drop it with the call.
    if (noted_ && m->QueryInterceptionHookPoint(Hook::PRE_SEND_STATUS)) oversized_calls().take(info_->server_context());
    m->Proceed();
  }

 private:
  grpc::experimental::ServerRpcInfo* info_;
  size_t max_bytes_;
  std::atomic<std::uint64_t>& too_large_;
  bool noted_ = false;
};

class RequestSizeInterceptorFactory final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  RequestSizeInterceptorFactory(size_t max_bytes, std::atomic<std::uint64_t>& too_large) : max_bytes_(max_bytes), too_large_(too_large) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(grpc::experimental::ServerRpcInfo* info) override {
    return new RequestSizeInterceptor(info, max_bytes_, too_large_);
  }

 private:
  size_t max_bytes_;
  std::atomic<std::uint64_t>& too_large_;
};

// Runs a handler body: the token check first, then the request's size (OversizedCalls),
// RequestError → its status, anything else INTERNAL.
template <typename F>
Status guarded(const std::string& token, grpc::ServerContextBase* ctx, F&& body) {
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
  if (std::optional<std::string> refused = oversized_calls().take(ctx)) return Status(StatusCode::RESOURCE_EXHAUSTED, *refused);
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
  Status SetModelRegions(ServerContext* ctx, const v1::SetModelRegionsRequest* req, v1::SetModelRegionsResponse* resp) override {
    return guarded(token_, ctx, [&] {
      ModelRequest r;
      r.regions_json = req->regions_json();
      for (int i = 0; i < req->regions_size(); ++i)
        r.regions.push_back(from_proto(req->regions(i), "model '" + req->name() + "': regions[" + std::to_string(i) + "]"));
      *resp->mutable_model() = to_proto(rt_.set_model_regions(req->name(), r));
      return Status::OK;
    });
  }
  Status ListModels(ServerContext* ctx, const v1::ListModelsRequest*, v1::ListModelsResponse* resp) override {
    return guarded(token_, ctx, [&] {
      for (const ModelInfo& m : rt_.models()) {
        v1::Model* pm = resp->add_models();
        *pm = to_proto(m);
        if (const auto mesh = rt_.background().mesh(m.id))
          for (const Eigen::Vector2f& p : footprint_hull(*mesh)) set_vec2(p, *pm->add_footprint());
      }
      return Status::OK;
    });
  }
  Status GetModelMesh(ServerContext* ctx, const v1::GetModelMeshRequest* req, v1::ModelMesh* resp) override {
    return guarded(token_, ctx, [&] {
      std::shared_ptr<const TriangleMesh> mesh;
      for (const ModelInfo& m : rt_.models())
        if (m.name == req->name()) mesh = rt_.background().mesh(m.id);
      if (!mesh) throw RequestError(RequestError::Code::not_found, "no model named '" + req->name() + "' (Models/ListModels has them)");
      resp->set_name(req->name());
      resp->mutable_vertices()->Reserve(static_cast<int>(3 * mesh->vertices.size()));
      for (const Eigen::Vector3f& v : mesh->vertices)
        for (int k = 0; k < 3; ++k) resp->add_vertices(v[k]);
      resp->mutable_triangles()->Reserve(static_cast<int>(3 * mesh->triangles.size()));
      for (const Eigen::Vector3i& t : mesh->triangles)
        for (int k = 0; k < 3; ++k) resp->add_triangles(static_cast<std::uint32_t>(t[k]));
      return Status::OK;
    });
  }

 private:
  Runtime& rt_;
  std::string token_;
};

// Events/Subscribe with gRPC's callback API: no thread waits per client. Each stream is a
// SubscribeStream (a ServerWriteReactor) with at most one write in flight. The publishing thread
// starts the write of every idle stream itself (its subscription's listener, after every queue
// has the events: StartWrite queues the message in gRPC and returns, it never waits for a
// client), and each stream's OnWriteDone (on a gRPC thread) starts its next write. No thread is
// woken to deliver an event: on a loaded 2-core machine every wake-up waits for a core. Registered
// by hand with grpc::ByteBuffer as the response type (as a generated raw method would): each
// event is serialised to protobuf once (PublishedEvent::wire, by the first stream that sends it)
// into one ByteBuffer whose slices every stream's write refers to (no copy per client). The wire
// format is flowput.v1.Event's. SubscribeBatches (`batched`) writes every event taken since the
// last write as one flowput.v1.EventBatch, built from the same per-event bytes: a batch is each
// event's bytes behind its field header (repeated field 1, length-delimited), so nothing is
// serialised twice and the event slices are shared, not copied.
class SubscribeStream;

// The streams, and one thread that cancels a dropped client's stream still stuck in a write after
// `cancel_after` (a client that stopped reading altogether would hold its call forever).
class Delivery {
 public:
  explicit Delivery(double cancel_after_s)
      : cancel_after_(std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(cancel_after_s))) {
    thread_ = std::thread([this] { run(); });
  }
  ~Delivery() { stop(); }
  void add(std::shared_ptr<SubscribeStream> s) {
    std::lock_guard lock(mutex_);
    streams_.push_back(std::move(s));
  }
  void remove(const SubscribeStream* s) {
    std::lock_guard lock(mutex_);
    std::erase_if(streams_, [&](const std::shared_ptr<SubscribeStream>& p) { return p.get() == s; });
    if (streams_.empty()) cv_.notify_all();
  }
  // Waits until every stream is done (OnDone), at most `timeout`; false if some are left.
  bool wait_empty(std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, timeout, [&] { return streams_.empty(); });
  }
  void stop() {
    {
      std::lock_guard lock(mutex_);
      stopping_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

 private:
  void run();
  const std::chrono::steady_clock::duration cancel_after_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stopping_ = false;
  std::vector<std::shared_ptr<SubscribeStream>> streams_;
  std::thread thread_;
};

class SubscribeStream final : public grpc::ServerWriteReactor<grpc::ByteBuffer> {
 public:
  SubscribeStream(grpc::CallbackServerContext* ctx, const v1::SubscribeRequest& req, bool batched, Runtime& rt, Delivery& delivery)
      : ctx_(ctx), objects_(req.objects()), touches_(req.touches()), layout_(req.layout()), batched_(batched), rt_(rt), delivery_(delivery) {}

  // Subscribes and starts streaming; `self` is this stream, kept alive until OnDone.
  void start(const std::shared_ptr<SubscribeStream>& self, bool initial_state) {
    self_ = self;
    sub_ = rt_.subscribe(initial_state);
    delivery_.add(self);
    sub_->set_listener([w = std::weak_ptr<SubscribeStream>(self)] {
      if (const auto s = w.lock()) s->pump();
    });
    pump();  // the initial state and whatever came before the listener
  }

  // Starts the next write if none is in flight, or finishes the stream when it has ended. Any thread.
  void pump() {
    const grpc::ByteBuffer* next = nullptr;
    std::optional<Status> end;
    {
      std::lock_guard lock(mutex_);
      if (writing_ || finished_) return;
      if (pending_.empty() && !cancelled_) {
        std::vector<EventPtr> got;
        state_ = sub_->take(got);
        for (EventPtr& p : got)
          if (wanted(p->event.kind)) pending_.push_back(std::move(p));
      }
      if (cancelled_) {
        end = Status(StatusCode::CANCELLED, "the client went away");
      } else if (!pending_.empty() && batched_) {
        current_.assign(std::make_move_iterator(pending_.begin()), std::make_move_iterator(pending_.end()));
        pending_.clear();
        batch_ = batch_of(current_);
        next = &batch_;
        writing_ = true;
      } else if (!pending_.empty()) {
        current_.assign(1, std::move(pending_.front()));
        pending_.pop_front();
        next = current_.front()->wire<grpc::ByteBuffer>(serialise).get();
        writing_ = true;
      } else if (state_ == Subscription::State::dropped) {
        end = Status(StatusCode::RESOURCE_EXHAUSTED, sub_->reason());
      } else if (state_ == Subscription::State::closed) {
        end = Status(StatusCode::UNAVAILABLE, sub_->reason());
      }
      if (end) finished_ = true;
    }
    // Outside the lock: the reactions these lead to may run on other threads at once.
    if (next) StartWrite(next);
    else if (end) Finish(*end);
  }

  // A dropped subscriber whose write has not completed for `after`: its client stopped reading.
  void cancel_if_stuck(std::chrono::steady_clock::time_point now, std::chrono::steady_clock::duration after) {
    std::lock_guard lock(mutex_);
    if (finished_ || !writing_ || sub_->state() != Subscription::State::dropped) return;
    if (!dropped_seen_) dropped_seen_ = now;
    else if (now - *dropped_seen_ > after) ctx_->TryCancel();  // not finished: the call and its context are alive
  }

  void OnWriteDone(bool ok) override {
    {
      std::lock_guard lock(mutex_);
      writing_ = false;
      current_.clear();
      batch_.Clear();
      if (!ok) cancelled_ = true;
    }
    pump();
  }
  void OnCancel() override {
    {
      std::lock_guard lock(mutex_);
      cancelled_ = true;
    }
    pump();  // finishes now, or when the write in flight fails
  }
  void OnDone() override {
    if (sub_) {
      sub_->set_listener({});
      rt_.unsubscribe(sub_);
    }
    delivery_.remove(this);
    const std::shared_ptr<SubscribeStream> last = std::move(self_);  // may be the last owner: nothing after this
  }

 private:
  bool wanted(EventKind k) const { return is_touch(k) ? touches_ : is_layout(k) ? layout_ : objects_; }
  static std::shared_ptr<const grpc::ByteBuffer> serialise(const Event& e) {
    v1::Event msg;
    to_proto(e, msg);
    std::string bytes;
    msg.SerializeToString(&bytes);
    grpc::Slice slice(bytes);
    return std::make_shared<const grpc::ByteBuffer>(&slice, 1);
  }
  // flowput.v1.EventBatch of `events`: per event the header of field 1 (wire type 2) and the
  // event's length as a varint, then the event's own bytes.
  static grpc::ByteBuffer batch_of(const std::vector<EventPtr>& events) {
    std::vector<grpc::Slice> slices;
    slices.reserve(events.size() * 2);
    std::vector<grpc::Slice> parts;
    for (const EventPtr& e : events) {
      const auto& wire = e->wire<grpc::ByteBuffer>(serialise);
      parts.clear();
      (void)wire->Dump(&parts);  // references to the shared slices, no copy
      std::uint8_t header[11];
      size_t n = 0;
      header[n++] = 0x0A;  // field 1, length-delimited
      for (size_t len = wire->Length(); ; len >>= 7) {
        const auto byte = static_cast<std::uint8_t>(len & 0x7F);
        if (len < 0x80) {
          header[n++] = byte;
          break;
        }
        header[n++] = byte | 0x80;
      }
      slices.emplace_back(header, n);
      for (grpc::Slice& p : parts) slices.push_back(std::move(p));
    }
    return grpc::ByteBuffer(slices.data(), slices.size());
  }

  grpc::CallbackServerContext* const ctx_;
  const bool objects_, touches_, layout_, batched_;
  Runtime& rt_;
  Delivery& delivery_;
  std::shared_ptr<SubscribeStream> self_;
  std::shared_ptr<Subscription> sub_;
  std::mutex mutex_;
  std::deque<EventPtr> pending_;  // taken from the subscription, of the kinds asked for, not yet written
  std::vector<EventPtr> current_;  // the events being written (they hold the bytes the write uses)
  grpc::ByteBuffer batch_;          // the EventBatch being written (batched streams)
  Subscription::State state_ = Subscription::State::open;
  bool writing_ = false, finished_ = false, cancelled_ = false;
  std::optional<std::chrono::steady_clock::time_point> dropped_seen_;
};

void Delivery::run() {
  std::vector<std::shared_ptr<SubscribeStream>> streams;
  std::unique_lock lock(mutex_);
  while (!stopping_) {
    cv_.wait_for(lock, std::chrono::milliseconds(250), [&] { return stopping_; });
    if (stopping_) break;
    streams = streams_;
    lock.unlock();
    const auto now = std::chrono::steady_clock::now();
    for (const auto& s : streams) s->cancel_if_stuck(now, cancel_after_);
    streams.clear();  // outside every lock: a stream done meanwhile is freed here
    lock.lock();
  }
}

// A stream refused before it starts (the token, an empty subscription).
class RefusedStream final : public grpc::ServerWriteReactor<grpc::ByteBuffer> {
 public:
  explicit RefusedStream(const Status& s) { Finish(s); }
  void OnDone() override { delete this; }
};

class EventsService final : public grpc::Service {
 public:
  EventsService(Runtime& rt, std::string token, double cancel_dropped_after_s)
      : rt_(rt), token_(std::move(token)), delivery_(cancel_dropped_after_s) {
    AddMethod(new grpc::internal::RpcServiceMethod("/flowput.v1.Events/Subscribe", grpc::internal::RpcMethod::SERVER_STREAMING, nullptr));
    MarkMethodCallback(0, new grpc::internal::CallbackServerStreamingHandler<v1::SubscribeRequest, grpc::ByteBuffer>(
                              [this](grpc::CallbackServerContext* ctx, const v1::SubscribeRequest* req) { return subscribe(ctx, req, false); }));
    AddMethod(new grpc::internal::RpcServiceMethod("/flowput.v1.Events/SubscribeBatches", grpc::internal::RpcMethod::SERVER_STREAMING, nullptr));
    MarkMethodCallback(1, new grpc::internal::CallbackServerStreamingHandler<v1::SubscribeRequest, grpc::ByteBuffer>(
                              [this](grpc::CallbackServerContext* ctx, const v1::SubscribeRequest* req) { return subscribe(ctx, req, true); }));
  }
  // Waits for every stream to be done (after the server's Shutdown cancelled them), then ends the thread.
  void stop() {
    if (!delivery_.wait_empty(std::chrono::seconds(5))) std::fprintf(stderr, "flowput serve: event streams still open at shutdown\n");
    delivery_.stop();
  }

 private:
  grpc::ServerWriteReactor<grpc::ByteBuffer>* subscribe(grpc::CallbackServerContext* ctx, const v1::SubscribeRequest* req, bool batched) {
    SubscribeStream* made = nullptr;
    const Status st = guarded(token_, ctx, [&]() -> Status {
      if (!req->objects() && !req->touches() && !req->layout())
        return Status(StatusCode::INVALID_ARGUMENT, "subscribe to something: set objects, touches, layout or several");
      auto s = std::make_shared<SubscribeStream>(ctx, *req, batched, rt_, delivery_);
      s->start(s, req->initial_state());
      made = s.get();
      return Status::OK;
    });
    if (made) return made;
    return new RefusedStream(st);
  }
  Runtime& rt_;
  std::string token_;
  Delivery delivery_;
};

class StatusService final : public v1::Status::Service {
 public:
  StatusService(Runtime& rt, std::string token, const std::atomic<std::uint64_t>& too_large)
      : rt_(rt), token_(std::move(token)), too_large_(too_large) {}
  Status GetStatus(ServerContext* ctx, const v1::GetStatusRequest*, v1::GetStatusResponse* resp) override {
    return guarded(token_, ctx, [&] {
      to_proto(rt_.status(), *resp);
      for (const std::string& s : not_served_rpcs()) resp->add_not_served(s);
      resp->set_requests_too_large(too_large_.load(std::memory_order_relaxed));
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
  const std::atomic<std::uint64_t>& too_large_;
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

// Elements, object content and surface: over the Runtime's SceneState (scene_state.hpp); the
// background thread lays the elements out (layout_worker.hpp).
std::function<bool(int)> tracked_check(Runtime& rt) {
  return [&rt](int id) {
    for (const ObjectInfo& o : rt.tracked_objects())
      if (o.object_id == id) return true;
    return false;
  };
}

class ElementsService final : public v1::Elements::Service {
 public:
  ElementsService(Runtime& rt, std::string token) : rt_(rt), token_(std::move(token)) {}
  Status PutElement(ServerContext* c, const v1::PutElementRequest* req, v1::ElementResponse* resp) override {
    return guarded(token_, c, [&] {
      if (!req->has_element()) throw RequestError(RequestError::Code::invalid_argument, "element is missing");
      ElementSpec e = from_proto(req->element(), rt_.scene().limits(), true);
      to_proto(rt_.scene().put_element(std::move(e), tracked_check(rt_)), *resp->mutable_placement());
      return Status::OK;
    });
  }
  Status UpdateElement(ServerContext* c, const v1::UpdateElementRequest* req, v1::ElementResponse* resp) override {
    return guarded(token_, c, [&] {
      if (!req->has_element()) throw RequestError(RequestError::Code::invalid_argument, "element is missing");
      const std::vector<std::string> fields(req->fields().begin(), req->fields().end());
      const bool content = std::find(fields.begin(), fields.end(), "content") != fields.end();
      const bool anchor = std::find(fields.begin(), fields.end(), "anchor") != fields.end();
      if (anchor && !req->element().has_anchor())
        throw RequestError(RequestError::Code::invalid_argument, "element '" + req->element().element_id() + "': anchor is missing");
      if (!rt_.scene().element(req->element().element_id()))
        throw RequestError(RequestError::Code::not_found, "element '" + req->element().element_id() + "' is not there (put it first)");
      v1::Element copy = req->element();
      if (!content) copy.clear_content();
      ElementSpec e = content ? from_proto(copy, rt_.scene().limits(), true) : from_proto(copy, rt_.scene().limits(), false);
      to_proto(rt_.scene().update_element(e, fields, tracked_check(rt_)), *resp->mutable_placement());
      return Status::OK;
    });
  }
  Status MoveElement(ServerContext* c, const v1::MoveElementRequest* req, v1::ElementResponse* resp) override {
    return guarded(token_, c, [&] {
      const ElementAnchor a = from_proto(req->anchor(), "element '" + req->element_id() + "'.anchor");
      to_proto(rt_.scene().move_element(req->element_id(), a, tracked_check(rt_)), *resp->mutable_placement());
      return Status::OK;
    });
  }
  Status RemoveElement(ServerContext* c, const v1::RemoveElementRequest* req, v1::ElementResponse* resp) override {
    return guarded(token_, c, [&] {
      to_proto(rt_.scene().remove_element(req->element_id()), *resp->mutable_placement());
      return Status::OK;
    });
  }
  Status GetLayout(ServerContext* c, const v1::GetLayoutRequest*, v1::GetLayoutResponse* resp) override {
    return guarded(token_, c, [&] {
      const LayoutReport r = rt_.scene().layout();
      const std::vector<ElementSpec> specs = rt_.scene().elements();
      for (const Placement& p : r.placements) {
        v1::Placement* pp = resp->add_placements();
        to_proto(p, *pp);
        const auto spec = std::find_if(specs.begin(), specs.end(), [&](const ElementSpec& e) { return e.id == p.id; });
        if (spec != specs.end()) set_vec2(spec->size, *pp->mutable_size());
      }
      resp->set_layout_update(r.updates);
      resp->set_status(r.status);
      return Status::OK;
    });
  }

 private:
  Runtime& rt_;
  std::string token_;
};

class ObjectContentService final : public v1::ObjectContent::Service {
 public:
  ObjectContentService(Runtime& rt, std::string token) : rt_(rt), token_(std::move(token)) {}
  Status SetObjectTexture(ServerContext* c, const v1::SetObjectTextureRequest* req, v1::ObjectContentResponse*) override {
    return guarded(token_, c, [&] {
      int key = 0, model_id = 0;
      if (req->object_id() != 0) {
        const int id = static_cast<int>(std::min<std::uint32_t>(req->object_id(), 1u << 30));
        for (const ObjectInfo& o : rt_.tracked_objects())
          if (o.object_id == id) key = id, model_id = o.model_id;
        if (!key) throw RequestError(RequestError::Code::not_found, "object " + std::to_string(id) + " is not tracked now");
      } else {
        for (const ModelInfo& m : rt_.models())
          if (m.id == static_cast<int>(req->model_id())) model_id = m.id;
        if (!model_id)
          throw RequestError(RequestError::Code::not_found, "give a tracked object_id, or object_id 0 and a registered model_id (got model_id " +
                                                                std::to_string(req->model_id()) + ")");
        key = SceneState::model_key(model_id);
      }
      const SceneLimits& lim = rt_.scene().limits();
      if (req->has_uv_image()) {
        const auto mesh = rt_.background().mesh(model_id);
        if (!mesh || mesh->uv.empty())
          throw RequestError(RequestError::Code::invalid_argument,
                             "uv_image: model " + std::to_string(model_id) + "'s mesh has no UV coordinates (use region_colors, or register a mesh with UVs)");
        rt_.scene().set_texture(key, std::make_shared<const render::RgbaImage>(decode_rgba(from_proto(req->uv_image()), lim, "uv_image")));
      } else if (req->has_region_colors()) {
        std::map<std::string, render::Rgba8> colours;
        for (const v1::RegionColor& rc : req->region_colors().colors()) {
          if (rc.region().empty()) throw RequestError(RequestError::Code::invalid_argument, "region_colors: a colour without a region name");
          const std::uint32_t v = rc.rgba();
          colours[rc.region()] = render::Rgba8{static_cast<std::uint8_t>(v >> 24), static_cast<std::uint8_t>(v >> 16),
                                               static_cast<std::uint8_t>(v >> 8), static_cast<std::uint8_t>(v)};
        }
        if (colours.empty()) throw RequestError(RequestError::Code::invalid_argument, "region_colors is empty");
        std::string names;
        std::set<std::string> known;
        for (const ModelInfo& m : rt_.models())
          if (m.id == model_id)
            for (const auto& r : m.regions.regions) known.insert(r.name), names += (names.empty() ? "" : ", ") + r.name;
        for (const auto& [region, colour] : colours)
          if (!known.count(region))
            throw RequestError(RequestError::Code::invalid_argument, "region_colors: model " + std::to_string(model_id) + " has no touch region '" + region +
                                                                         "' (its regions: " + (names.empty() ? "none" : names) + ")");
        rt_.scene().set_region_colours(key, std::move(colours));
      } else {
        throw RequestError(RequestError::Code::invalid_argument, "give a texture: uv_image or region_colors");
      }
      return Status::OK;
    });
  }
  Status SetContextLayer(ServerContext* c, const v1::SetContextLayerRequest* req, v1::ObjectContentResponse*) override {
    return guarded(token_, c, [&] {
      const int id = static_cast<int>(std::min<std::uint32_t>(req->object_id(), 1u << 30));
      if (!tracked_check(rt_)(id)) throw RequestError(RequestError::Code::not_found, "object " + std::to_string(id) + " is not tracked now");
      const SceneLimits& lim = rt_.scene().limits();
      const double mpp = req->metres_per_pixel(), yaw = req->yaw();
      if (!std::isfinite(mpp) || mpp <= 0) throw RequestError(RequestError::Code::invalid_argument, "metres_per_pixel must be > 0 (finite)");
      if (!std::isfinite(yaw)) throw RequestError(RequestError::Code::invalid_argument, "yaw is NaN or infinite");
      auto img = std::make_shared<const render::RgbaImage>(decode_rgba(from_proto(req->image()), lim, "image"));
      if (img->width * mpp > lim.max_layer_extent || img->height * mpp > lim.max_layer_extent)
        throw RequestError(RequestError::Code::invalid_argument, "the layer would be " + std::to_string(img->width * mpp) + " x " +
                                                                     std::to_string(img->height * mpp) + " m on the table: the limit is 2 m a side");
      rt_.scene().set_context_layer(id, std::move(img), mpp, yaw);
      return Status::OK;
    });
  }
  Status ClearObjectContent(ServerContext* c, const v1::ClearObjectContentRequest* req, v1::ObjectContentResponse*) override {
    return guarded(token_, c, [&] {
      rt_.scene().clear_content(static_cast<int>(std::min<std::uint32_t>(req->object_id(), 1u << 30)));
      return Status::OK;
    });
  }

 private:
  Runtime& rt_;
  std::string token_;
};

class SurfaceService final : public v1::Surface::Service {
 public:
  SurfaceService(Runtime& rt, std::string token) : rt_(rt), token_(std::move(token)) {}
  Status SetWeights(ServerContext* c, const v1::SetWeightsRequest* req, v1::SurfaceResponse*) override {
    return guarded(token_, c, [&] {
      if (!req->has_weights()) throw RequestError(RequestError::Code::invalid_argument, "weights is missing");
      const v1::ProjectabilityWeights& w = req->weights();
      rt_.scene().set_weights(static_cast<float>(w.colour_edges()), static_cast<float>(w.darkness()), static_cast<float>(w.depth_edges()),
                              static_cast<float>(w.user_mask()));
      return Status::OK;
    });
  }
  Status SetViewers(ServerContext* c, const v1::SetViewersRequest* req, v1::SurfaceResponse*) override {
    return guarded(token_, c, [&] {
      std::vector<layout::Viewer> viewers;
      for (const v1::Viewer& v : req->viewers()) viewers.push_back(from_proto(v));
      rt_.set_viewers(std::move(viewers));
      return Status::OK;
    });
  }
  Status GetViewers(ServerContext* c, const v1::GetViewersRequest*, v1::GetViewersResponse* resp) override {
    return guarded(token_, c, [&] {
      for (const layout::Viewer& v : rt_.scene().viewers()) to_proto(v, *resp->add_viewers());
      return Status::OK;
    });
  }
  Status SetUserMask(ServerContext* c, const v1::SetUserMaskRequest* req, v1::SurfaceResponse*) override {
    return guarded(token_, c, [&] {
      if (!req->has_mask()) rt_.scene().set_user_mask({});
      else rt_.scene().set_user_mask(decode_gray(from_proto(req->mask()), rt_.scene().limits(), "mask"));
      return Status::OK;
    });
  }
  Status GetMap(ServerContext* c, const v1::GetMapRequest* req, v1::GetMapResponse* resp) override {
    return guarded(token_, c, [&] {
      // A bad request is refused as such whatever the state (before "no map yet").
      if (req->encoding() != v1::Image::RAW_GRAY8 && req->encoding() != v1::Image::PNG && req->encoding() != v1::Image::ENCODING_UNSPECIFIED)
        throw RequestError(RequestError::Code::invalid_argument, "encoding: the map comes as PNG or RAW_GRAY8");
      const cv::Mat1b P = rt_.scene().map();
      if (P.empty())
        throw RequestError(RequestError::Code::failed_precondition, "no projectability map yet: the background thread has not had a frame");
      const surface::TableGrid& g = rt_.scene().grid();
      v1::Image* img = resp->mutable_map();
      img->set_width(static_cast<std::uint32_t>(P.cols));
      img->set_height(static_cast<std::uint32_t>(P.rows));
      if (req->encoding() == v1::Image::RAW_GRAY8) {
        img->set_encoding(v1::Image::RAW_GRAY8);
        img->set_data(std::string(reinterpret_cast<const char*>(P.data), P.total()));
      } else if (req->encoding() == v1::Image::PNG || req->encoding() == v1::Image::ENCODING_UNSPECIFIED) {
        std::vector<std::uint8_t> buf;
        cv::imencode(".png", P, buf);
        img->set_encoding(v1::Image::PNG);
        img->set_data(std::string(buf.begin(), buf.end()));
      } else {
        throw RequestError(RequestError::Code::invalid_argument, "encoding: the map comes as PNG or RAW_GRAY8");
      }
      resp->mutable_origin_table()->set_x(g.centre(0, 0).x());
      resp->mutable_origin_table()->set_y(g.centre(0, 0).y());
      resp->set_cell(g.cell);
      return Status::OK;
    });
  }
  Status GetTable(ServerContext* c, const v1::GetTableRequest*, v1::GetTableResponse* resp) override {
    return guarded(token_, c, [&] {
      const RuntimeStatus st = rt_.status();
      const perception::TableStatus& t = st.table_model;
      v1::TableModelHealth* h = resp->mutable_table_model();
      h->set_state(perception::to_string(t.state));
      h->set_ok(t.ok);
      h->set_message(st.table_known ? t.message : st.table_error);
      h->set_frames_learned(t.frames);
      h->set_relearned(t.relearned);
      h->set_valid_share(t.valid_share);
      h->set_modelled_share(t.modelled_share);
      h->set_learned_share(t.learned_share);
      h->set_plane_correction_m(t.plane_correction_m);
      h->set_plane_correction_deg(t.plane_correction_deg);
      h->set_plane_refit_frame(st.table_pose_frame);
      // The projector the layout uses (`serve --calibration`, or the simulator's), else a sim: source's own.
      std::optional<LayoutWorkerConfig::Projector> proj = rt_.config().background.projector;
      if (!proj && rt_.sim_source())
        proj = LayoutWorkerConfig::Projector{rt_.sim_source()->simulator().projector_camera(), rt_.sim_source()->simulator().T_table_projector()};
      if (proj) {
        for (const Eigen::Vector2f& p : projector_frame_on_table(proj->model, proj->T_table_projector))
          set_vec2(p, *resp->add_projector_frame_table());
        to_proto(Eigen::Vector3f(proj->T_table_projector.translation()), *resp->mutable_projector_centre_table());
      }
      for (const auto& [id, clip] : rt_.scene().layer_clips()) {
        v1::MaxSpaceContour* m = resp->add_max_space();
        m->set_object_id(static_cast<std::uint32_t>(id));
        for (const Eigen::Vector2f& p : clip) set_vec2(p, *m->add_points_table());
      }
      resp->set_frame(st.frames_processed);
      return Status::OK;
    });
  }

 private:
  Runtime& rt_;
  std::string token_;
};

}  // namespace

struct GrpcServer::Impl {
  Runtime& rt;
  GrpcServerConfig cfg;
  std::atomic<std::uint64_t> too_large{0};  // requests refused for their size (RequestSizeInterceptor)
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
  bool stopping = false;

  Impl(Runtime& r, GrpcServerConfig c)
      : rt(r),
        cfg(std::move(c)),
        models(r, cfg.token),
        events(r, cfg.token, cfg.cancel_dropped_after_s),
        status(r, cfg.token, too_large),
        simulation(r, cfg.token),
        elements(r, cfg.token),
        content(r, cfg.token),
        surface(r, cfg.token) {}
};

GrpcServer::GrpcServer(Runtime& runtime, GrpcServerConfig cfg) {
  if (!is_loopback(cfg.listen) && cfg.token.empty())
    throw InputError("--listen " + cfg.listen, "listening beyond this machine needs a token (--token T) that every call must carry");
  impl_ = std::make_unique<Impl>(runtime, std::move(cfg));
  grpc::ServerBuilder b;
  b.AddListeningPort(impl_->cfg.listen, grpc::InsecureServerCredentials(), &impl_->port);
  const size_t transport_max = std::min<size_t>(std::max(impl_->cfg.max_message_bytes, impl_->cfg.transport_max_message_bytes), INT_MAX);
  b.SetMaxReceiveMessageSize(static_cast<int>(transport_max));
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(std::make_unique<RequestSizeInterceptorFactory>(impl_->cfg.max_message_bytes, impl_->too_large));
  b.experimental().SetInterceptorCreators(std::move(interceptors));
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
}

GrpcServer::~GrpcServer() { shutdown(); }

int GrpcServer::port() const { return impl_->port; }

std::shared_ptr<grpc::Channel> GrpcServer::in_process_channel() {
  grpc::ChannelArguments args;
  args.SetMaxSendMessageSize(-1);
  args.SetMaxReceiveMessageSize(-1);
  return impl_->server->InProcessChannel(args);
}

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
  // Streams end when their subscription closes; calls still running after the deadline are cancelled.
  impl_->rt.bus().close_all("the server is shutting down");
  impl_->server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(1));
  impl_->events.stop();
}

void GrpcServer::wait() {
  if (impl_ && impl_->server) impl_->server->Wait();
}

}  // namespace flowput::server
