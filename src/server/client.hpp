#pragma once
// A small C++ client of the FlowPut API (proto/flowput/v1), in the server's plain value types, so
// an application needs neither the generated code nor gRPC in its own headers. Target
// flowput::client; examples/client_example.cpp shows it in use.
//
// Errors: every call throws ClientError with the gRPC status code's name and the server's reason
// (INVALID_ARGUMENT "model 'x': the mesh does not load: ...").
//
// Thread safety: one Client may be used from several threads (gRPC channels and stubs are
// thread-safe); an EventStream belongs to one thread; an EventCallbackStream's handler runs on
// gRPC's threads.
#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "server/event.hpp"
#include "server/model_registry.hpp"
#include "server/runtime.hpp"
#include "sim/hand.hpp"

namespace flowput::server {

struct ClientOptions {
  std::string address = "127.0.0.1:50151";  // host:port of `flowput serve`
  std::string token;                         // sent as "authorization: Bearer <token>" when set
  double timeout_s = 30;                     // deadline of each unary call, seconds
};

class ClientError : public std::runtime_error {
 public:
  ClientError(int code, std::string code_name, const std::string& message)
      : std::runtime_error(code_name + ": " + message), code_(code), code_name_(std::move(code_name)), message_(message) {}
  int code() const { return code_; }                   // grpc::StatusCode
  const std::string& code_name() const { return code_name_; }  // "INVALID_ARGUMENT"
  const std::string& message() const { return message_; }

 private:
  int code_;
  std::string code_name_, message_;
};

// A server stream of events. next() blocks until the next event; false when the stream ended
// (then error() says how: nullopt for a clean end, else the status, e.g. RESOURCE_EXHAUSTED when
// the server dropped this client for being too slow).
class EventStream {
 public:
  virtual ~EventStream() = default;
  virtual bool next(Event& out) = 0;
  virtual void cancel() = 0;
  virtual std::optional<ClientError> error() = 0;
};

// A server stream of events handed to a function as they arrive (gRPC's callback API, a
// ClientReadReactor): the handler runs on one of gRPC's own threads, the one that read the
// message, so no thread of the application waits per stream and none is woken per event. The
// handler must be quick and must not block (it holds up this stream's next read, and may hold up
// other streams on the same connection); it is never called concurrently for one stream, and in
// the stream's order. If it throws, the stream is cancelled and error() is that exception's text
// (UNKNOWN). Destroying the stream cancels it and waits until gRPC is done with it (no handler
// call after the destructor): do not destroy it from inside its own handler.
class EventCallbackStream {
 public:
  virtual ~EventCallbackStream() = default;
  virtual void cancel() = 0;
  // Waits up to `timeout` for the stream to end; true when it has (error() then says how, as
  // EventStream::error(); after cancel(), CANCELLED).
  virtual bool wait(std::chrono::milliseconds timeout) = 0;
  virtual std::optional<ClientError> error() = 0;
};
using EventHandler = std::function<void(const Event&)>;

class Client {
 public:
  explicit Client(ClientOptions options = {});
  ~Client();

  // regions_json: a touch region file's text (docs/TOUCH.md), empty for none.
  ModelInfo register_model_file(const std::string& name, const std::string& path_on_server, const std::string& unit = "m",
                                bool symmetric = false, const std::string& regions_json = {});
  ModelInfo register_model_bytes(const std::string& name, const std::string& mesh_bytes, const std::string& format,
                                 const std::string& unit = "m", bool symmetric = false, const std::string& regions_json = {});
  // Replaces a registered model's touch regions by those of a region file's text (empty: none);
  // touches are named by them from the next frame on (Models/SetModelRegions).
  ModelInfo set_model_regions(const std::string& name, const std::string& regions_json);
  std::vector<ModelInfo> list_models();

  // Object events and/or touch events (EventKind::touch, Event::touch) and/or layout events
  // (EventKind::element_layout, Event::layout: an element's new place, docs/API.md "Events").
  std::unique_ptr<EventStream> subscribe(bool initial_state = false, bool objects = true, bool touches = false, bool layout = false);
  // The same events pushed to `on_event` on gRPC's threads (EventCallbackStream above).
  std::unique_ptr<EventCallbackStream> subscribe_callback(EventHandler on_event, bool initial_state = false, bool objects = true,
                                                          bool touches = false, bool layout = false);

  RuntimeStatus status();
  std::vector<std::string> not_served();
  void restart_source();

  // The Simulation service (source sim:SCENARIO).
  void set_object_pose(const std::string& object, const Pose& T_table_object);
  void set_hand_pose(const std::string& hand, const std::optional<sim::HandPose>& pose);
  void clear_overrides();

  // Elements (docs/API.md "Elements"): the content goes as PNG. Each returns the element's
  // latest placement (pending until the background thread laid it out).
  Placement put_element(const ElementSpec& e);
  Placement update_element(const ElementSpec& e, const std::vector<std::string>& fields);
  Placement move_element(const std::string& id, const ElementAnchor& anchor);
  Placement remove_element(const std::string& id);
  LayoutReport get_layout();
  // Surface: the projectability weights, the user mask (empty: none), the map P (0 good .. 255 unusable).
  void set_weights(float colour_edges, float darkness, float depth_edges, float user_mask);
  void set_user_mask(const cv::Mat1b& mask);
  struct Map {
    cv::Mat1b P;
    Eigen::Vector2f origin_table = Eigen::Vector2f::Zero();  // centre of pixel (0, 0), metres
    float cell = 0;                                          // metres a pixel
  };
  Map get_map();
  // Object content: object_id > 0 a tracked object, or 0 with model_id for every instance of a model.
  void set_object_texture(int object_id, int model_id, const render::RgbaImage& uv_image);
  void set_region_colours(int object_id, int model_id, const std::map<std::string, render::Rgba8>& colours);
  void set_context_layer(int object_id, const render::RgbaImage& image, double metres_per_pixel, double yaw);
  void clear_object_content(int object_id);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace flowput::server
