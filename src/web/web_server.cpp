// The HTTP and WebSocket endpoint with Boost.Beast (web_server.hpp). The only file that includes
// Beast: an HTTP session per connection serves static files or upgrades /ws to a WebSocket
// session; every connection runs on its own strand of the endpoint's io_context.
#include "web/web_server.hpp"

#include <boost/asio/dispatch.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "core/error.hpp"
#include "server/grpc_server.hpp"
#include "server/runtime.hpp"
#include "web/access.hpp"
#include "web/json_api.hpp"
#include "web/recorder.hpp"

namespace flowput::web {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

std::filesystem::path default_web_root() {
  if (const char* env = std::getenv("FLOWPUT_WEB_ROOT"); env && *env) return env;
#ifdef FLOWPUT_WEB_DIR
  return FLOWPUT_WEB_DIR;
#else
  return "web";
#endif
}

namespace {

// The latest frame's images as binary messages (json_api.hpp binary_message), made once for
// every socket that wants them.
struct FrameSet {
  std::int64_t frame = 0;
  std::shared_ptr<const std::string> depth, color, ir;  // null when the source has no such image
};

// The frame thread's copy of what a FrameSet is made from.
struct FrameCopy {
  std::int64_t frame = 0;
  double time_s = 0;
  CameraModel camera;
  Pose T_table_camera;
  DepthImage depth;
  ColorImage color;
  IrImage ir;
};

std::string frame_header(const FrameCopy& c, const char* type, int w, int h, const char* encoding) {
  nlohmann::json j;
  j["type"] = type;
  j["frame"] = c.frame;
  j["time_s"] = c.time_s;
  j["width"] = w;
  j["height"] = h;
  j["encoding"] = encoding;
  const Distortion& d = c.camera.distortion;
  j["camera"] = {{"width", c.camera.width}, {"height", c.camera.height}, {"fx", c.camera.fx}, {"fy", c.camera.fy}, {"cx", c.camera.cx},
                 {"cy", c.camera.cy}, {"k1", d.k1}, {"k2", d.k2}, {"p1", d.p1}, {"p2", d.p2}, {"k3", d.k3}};
  const Eigen::Matrix4d T = c.T_table_camera.inverse().matrix().cast<double>();
  std::vector<double> m;
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k) m.push_back(T(r, k));
  j["T_camera_table"] = m;
  return j.dump();
}

std::shared_ptr<const FrameSet> encode_frames(const FrameCopy& c, int jpeg_quality) {
  auto set = std::make_shared<FrameSet>();
  set->frame = c.frame;
  if (!c.depth.empty()) {
    std::string payload(c.depth.data.size() * 2, '\0');
    for (size_t i = 0; i < c.depth.data.size(); ++i) {
      const float z = c.depth.data[i];
      const auto mm = static_cast<std::uint16_t>(z > 0 && z < 65.535f ? z * 1000.0f + 0.5f : 0.0f);
      payload[2 * i] = static_cast<char>(mm & 0xFF);
      payload[2 * i + 1] = static_cast<char>(mm >> 8);
    }
    set->depth = std::make_shared<const std::string>(binary_message(frame_header(c, "depth", c.depth.width, c.depth.height, "u16_mm"), payload));
  }
  if (!c.color.empty()) {
    const cv::Mat rgb(c.color.height, c.color.width, CV_8UC3, const_cast<Rgb8*>(c.color.data.data()));
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    std::vector<std::uint8_t> jpg;
    cv::imencode(".jpg", bgr, jpg, {cv::IMWRITE_JPEG_QUALITY, jpeg_quality});
    set->color = std::make_shared<const std::string>(binary_message(frame_header(c, "color", c.color.width, c.color.height, "jpeg"),
                                                                    std::string_view(reinterpret_cast<const char*>(jpg.data()), jpg.size())));
  }
  if (!c.ir.empty()) {
    std::string payload(c.ir.data.size() * 2, '\0');
    for (size_t i = 0; i < c.ir.data.size(); ++i) {
      payload[2 * i] = static_cast<char>(c.ir.data[i] & 0xFF);
      payload[2 * i + 1] = static_cast<char>(c.ir.data[i] >> 8);
    }
    set->ir = std::make_shared<const std::string>(binary_message(frame_header(c, "ir", c.ir.width, c.ir.height, "u16"), payload));
  }
  return set;
}

const char* mime_type(const std::string& path) {
  const auto dot = path.rfind('.');
  const std::string ext = dot == std::string::npos ? "" : path.substr(dot + 1);
  if (ext == "html") return "text/html; charset=utf-8";
  if (ext == "js" || ext == "mjs") return "text/javascript; charset=utf-8";
  if (ext == "css") return "text/css; charset=utf-8";
  if (ext == "json") return "application/json";
  if (ext == "png") return "image/png";
  if (ext == "jpg" || ext == "jpeg") return "image/jpeg";
  if (ext == "svg") return "image/svg+xml";
  if (ext == "ico") return "image/x-icon";
  if (ext == "txt" || ext == "md") return "text/plain; charset=utf-8";
  return "application/octet-stream";
}

class WsSession;

}  // namespace

struct WebServer::Impl {
  server::Runtime& rt;
  WebServerConfig cfg;
  AccessPolicy policy;
  net::io_context ioc;
  tcp::acceptor acceptor{ioc};
  grpc::GenericStub stub;
  std::vector<std::thread> threads;
  std::string bound_host;
  int port = 0;
  std::atomic<bool> stopping{false};

  // The sockets (for shutdown and frames).
  mutable std::mutex sessions_mutex;
  std::map<const WsSession*, std::weak_ptr<WsSession>> sessions;

  // Calls in flight through the in-process channel (cancelled and waited for at shutdown).
  std::mutex calls_mutex;
  std::condition_variable calls_cv;
  std::set<grpc::ClientContext*> calls;

  // Frames: how many sockets want images, when the last were copied.
  std::atomic<int> frame_wanters{0};
  std::mutex frame_mutex;
  Clock::time_point last_copy{};
  bool encoding = false;  // one encode at a time; a frame that comes meanwhile is skipped

  // The socket's `record` message: every processed frame into a BOP recording.
  std::unique_ptr<Recorder> recorder;

  Impl(server::Runtime& r, server::GrpcServer& g, WebServerConfig c) : rt(r), cfg(std::move(c)), stub(g.in_process_channel()) {}

  void add(const std::shared_ptr<WsSession>& s);
  void remove(const WsSession* s);
  void on_frame(const sensor::SensorFrame& f, const Pose& T_table_camera, std::int64_t frame, double time_s);
  void deliver(const std::shared_ptr<const FrameSet>& set);
  void accept();
};

namespace {

// One WebSocket client: reads JSON messages, answers them, streams its subscription's events and
// the frames it asked for. At most one write in flight; replies first, then events, then frames.
class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket&& socket, WebServer::Impl& impl) : ws_(std::move(socket)), impl_(impl), stuck_timer_(ws_.get_executor()) {}

  void run(http::request<http::string_body> req) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.set_option(websocket::stream_base::decorator([](websocket::response_type& res) { res.set(http::field::server, "flowput"); }));
    ws_.read_message_max(0);  // the size is checked here, message by message (an oversized one gets an error, the socket stays)
    ws_.auto_fragment(false);
    ws_.async_accept(req, beast::bind_front_handler(&WsSession::on_accept, shared_from_this()));
  }

  // Any thread: new events or the end of the subscription (the bus's listener); one post at a time.
  void wake() {
    if (wake_posted_.exchange(true)) return;
    net::post(ws_.get_executor(), [w = weak_from_this()] {
      if (const auto s = w.lock()) {
        s->wake_posted_ = false;
        s->pump();
      }
    });
  }
  void offer_frames(const std::shared_ptr<const FrameSet>& set) {
    net::post(ws_.get_executor(), [w = weak_from_this(), set] {
      if (const auto s = w.lock()) s->take_frames(set);
    });
  }
  // Any thread: stop the events and close the socket.
  void close_from_outside() {
    detach();
    net::post(ws_.get_executor(), [s = shared_from_this()] { s->close(websocket::close_code::going_away); });
  }
  // Any thread: the subscription off (its listener first, so no wake comes after).
  void detach() {
    std::shared_ptr<server::Subscription> sub;
    {
      std::lock_guard lock(sub_mutex_);
      sub = std::move(sub_);
    }
    if (sub) {
      sub->set_listener({});
      impl_.rt.unsubscribe(sub);
    }
  }

 private:
  struct Out {
    std::shared_ptr<const std::string> data;
    bool binary = false;
  };

  void on_accept(beast::error_code ec) {
    if (ec) return finish();
    impl_.add(shared_from_this());
    replies_.push_back({std::make_shared<const std::string>(hello_message(impl_.cfg.max_message_bytes, impl_.cfg.max_frame_rate_hz)), false});
    pump();
    read();
  }

  void read() {
    if (closed_ || reading_) return;
    if (waiting() >= impl_.cfg.max_waiting) return;  // read again once replies went out
    reading_ = true;
    ws_.async_read_some(in_, 64 * 1024, beast::bind_front_handler(&WsSession::on_read, shared_from_this()));
  }

  size_t waiting() const { return replies_.size() + calls_in_flight_; }

  void on_read(beast::error_code ec, size_t n) {
    reading_ = false;
    if (ec) return finish();
    message_bytes_ += n;
    if (message_bytes_ > impl_.cfg.max_message_bytes) {
      oversized_ = true;
      in_.consume(in_.size());
    }
    if (!ws_.is_message_done()) return read();
    // The whole message is in: take it out of the buffer first (a reply may start the next read).
    ++messages_;
    const size_t bytes = message_bytes_;
    const bool oversized = oversized_, text = ws_.got_text();
    std::string message = oversized ? std::string() : beast::buffers_to_string(in_.data());
    in_.consume(in_.size());
    message_bytes_ = 0;
    oversized_ = false;
    if (oversized) {
      reply(error_message("", "RESOURCE_EXHAUSTED",
                          "message " + std::to_string(messages_) + " has " + std::to_string(bytes) + " bytes, over the limit of " +
                              std::to_string(impl_.cfg.max_message_bytes) + ": not read"));
    } else if (!text) {
      reply(error_message("", "INVALID_ARGUMENT", "message " + std::to_string(messages_) + " is binary: send JSON text messages (docs/API.md \"Web socket\")"));
    } else {
      handle(message);
    }
    read();
  }

  void handle(const std::string& text) {
    ClientMessage m;
    try {
      m = parse_client_message(text);
    } catch (const MessageError& e) {
      return reply(error_message(e.id_json, e.code, "message " + std::to_string(messages_) + ": " + e.what()));
    }
    try {
      switch (m.kind) {
        case ClientMessage::Kind::call: return start_call(m);
        case ClientMessage::Kind::subscribe: {
          detach();
          auto sub = impl_.rt.subscribe(m.initial_state);
          objects_ = m.objects, touches_ = m.touches, layout_ = m.layout;
          subscribe_id_ = m.id_json;
          sub->set_listener([w = weak_from_this()] {
            if (const auto s = w.lock()) s->wake();
          });
          {
            std::lock_guard lock(sub_mutex_);
            sub_ = std::move(sub);
          }
          return reply(reply_message(m.id_json, "{}"));
        }
        case ClientMessage::Kind::unsubscribe:
          detach();
          return reply(reply_message(m.id_json, "{}"));
        case ClientMessage::Kind::record: {
          // Stopping writes the frames still queued (at most RecorderConfig::max_queued_frames)
          // on this thread before it answers.
          const RecordingReport r = !m.record_name.empty() ? impl_.recorder->start(m.record_name, m.record_max_seconds)
                                    : m.record_stop        ? impl_.recorder->stop()
                                                           : impl_.recorder->report();
          return reply(reply_message(m.id_json, recording_json(r)));
        }
        case ClientMessage::Kind::frames: {
          const bool want = (m.depth || m.color || m.ir) && m.rate_hz > 0;
          if (want != wants_frames_) impl_.frame_wanters += want ? 1 : -1;
          wants_frames_ = want;
          want_depth_ = m.depth, want_color_ = m.color, want_ir_ = m.ir;
          frame_period_s_ = want ? 1.0 / std::min(m.rate_hz, impl_.cfg.max_frame_rate_hz) : 0;
          if (!want_depth_) depth_.reset();
          if (!want_color_) color_.reset();
          if (!want_ir_) ir_.reset();
          return reply(reply_message(m.id_json, "{}"));
        }
      }
    } catch (const MessageError& e) {
      reply(error_message(m.id_json, e.code, e.what()));
    }
  }

  struct Call {
    grpc::ClientContext ctx;
    grpc::ByteBuffer request, response;
  };

  void start_call(const ClientMessage& m) {
    const CallTarget target = find_call(m.method);
    const std::string bytes = request_bytes(target, m.request_json, "call " + m.method + ": request");
    auto call = std::make_shared<Call>();
    call->ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(static_cast<long>(impl_.cfg.call_timeout_s * 1000)));
    if (!impl_.cfg.token.empty()) call->ctx.AddMetadata("authorization", "Bearer " + impl_.cfg.token);
    grpc::Slice slice(bytes);
    call->request = grpc::ByteBuffer(&slice, 1);
    {
      std::lock_guard lock(impl_.calls_mutex);
      if (impl_.stopping) throw MessageError("UNAVAILABLE", "the server is shutting down", m.id_json);
      impl_.calls.insert(&call->ctx);
    }
    ++calls_in_flight_;
    WebServer::Impl* impl = &impl_;
    impl_.stub.UnaryCall(&call->ctx, target.path, grpc::StubOptions(), &call->request, &call->response,
                         [call, target, id = m.id_json, w = weak_from_this(), ex = ws_.get_executor(), impl](grpc::Status st) {
                           std::string msg;
                           if (st.ok()) {
                             std::vector<grpc::Slice> slices;
                             std::string out;
                             if (call->response.Dump(&slices).ok())
                               for (const grpc::Slice& s : slices) out.append(reinterpret_cast<const char*>(s.begin()), s.size());
                             try {
                               msg = reply_message(id, response_json(target, out));
                             } catch (const MessageError& e) {
                               msg = error_message(id, e.code, e.what());
                             }
                           } else {
                             msg = error_message(id, status_code_name(st.error_code()), st.error_message());
                           }
                           net::post(ex, [w, msg = std::move(msg)]() mutable {
                             if (const auto s = w.lock()) s->call_done(std::move(msg));
                           });
                           std::lock_guard lock(impl->calls_mutex);
                           impl->calls.erase(&call->ctx);
                           impl->calls_cv.notify_all();
                         });
  }

  void call_done(std::string msg) {
    --calls_in_flight_;
    reply(std::move(msg));
    read();
  }

  void reply(std::string msg) {
    replies_.push_back({std::make_shared<const std::string>(std::move(msg)), false});
    pump();
  }

  void take_frames(const std::shared_ptr<const FrameSet>& set) {
    if (!wants_frames_ || closed_) return;
    const auto now = Clock::now();
    if (frames_sent_ && std::chrono::duration<double>(now - last_frame_).count() < frame_period_s_ * 0.95) return;
    if (want_depth_ && set->depth) depth_ = set->depth;  // a newer frame replaces one not sent yet
    if (want_color_ && set->color) color_ = set->color;
    if (want_ir_ && set->ir) ir_ = set->ir;
    last_frame_ = now;
    frames_sent_ = true;
    pump();
  }

  // Starts the next write when none is in flight: a reply, else the events queued, else a frame.
  void pump() {
    if (closed_) return;
    std::shared_ptr<server::Subscription> sub;
    {
      std::lock_guard lock(sub_mutex_);
      sub = sub_;
    }
    if (writing_) {
      if (sub && sub->state() == server::Subscription::State::dropped) arm_stuck_timer();
      return;
    }
    if (replies_.empty() && sub) take_events(*sub);
    Out next;
    if (!replies_.empty()) {
      next = std::move(replies_.front());
      replies_.pop_front();
    } else if (depth_) {
      next = {std::move(depth_), true};
    } else if (color_) {
      next = {std::move(color_), true};
    } else if (ir_) {
      next = {std::move(ir_), true};
    } else {
      return;
    }
    writing_ = true;
    current_ = std::move(next);
    ws_.binary(current_.binary);
    ws_.async_write(net::buffer(*current_.data), beast::bind_front_handler(&WsSession::on_write, shared_from_this()));
    read();  // replies went out: reading may resume
  }

  // The subscription's queued events as one {"events": [...]} reply (each event's JSON made once
  // for every socket), or its end as an error with the subscribe message's id.
  void take_events(server::Subscription& sub) {
    std::vector<server::EventPtr> got;
    const auto state = sub.take(got);
    std::vector<const std::string*> texts;
    std::vector<std::shared_ptr<const std::string>> keep;
    for (const server::EventPtr& p : got) {
      const server::EventKind k = p->event.kind;
      if (!(server::is_touch(k) ? touches_ : server::is_layout(k) ? layout_ : objects_)) continue;
      keep.push_back(p->wire<std::string, 1>([](const server::Event& e) { return new std::string(event_json(e)); }));
      texts.push_back(keep.back().get());
    }
    if (!texts.empty()) replies_.push_back({std::make_shared<const std::string>(events_message(texts)), false});
    if (state == server::Subscription::State::open || !got.empty()) return;
    const bool dropped = state == server::Subscription::State::dropped;
    replies_.push_back({std::make_shared<const std::string>(error_message(subscribe_id_, dropped ? "RESOURCE_EXHAUSTED" : "UNAVAILABLE", sub.reason())), false});
    detach();
  }

  void on_write(beast::error_code ec, size_t) {
    writing_ = false;
    current_ = {};
    ++writes_;
    if (ec) return finish();
    if (close_after_write_) {
      close_after_write_ = false;
      return start_close();
    }
    pump();
  }

  // A dropped client whose write does not complete within cancel_dropped_after_s stopped reading: closed.
  void arm_stuck_timer() {
    if (stuck_armed_) return;
    stuck_armed_ = true;
    const std::uint64_t at = writes_;
    stuck_timer_.expires_after(std::chrono::milliseconds(static_cast<long>(impl_.cfg.cancel_dropped_after_s * 1000)));
    stuck_timer_.async_wait([s = shared_from_this(), at](beast::error_code ec) {
      s->stuck_armed_ = false;
      if (!ec && s->writing_ && s->writes_ == at) {
        beast::error_code ignored;
        beast::get_lowest_layer(s->ws_).socket().close(ignored);
      }
    });
  }

  // A close handshake may not overlap a write: it waits for the one in flight.
  void close(websocket::close_code code) {
    if (closed_) return;
    closed_ = true;
    close_code_ = code;
    if (writing_) close_after_write_ = true;
    else start_close();
  }
  void start_close() {
    ws_.async_close(close_code_, [s = shared_from_this()](beast::error_code) { s->finish(); });
  }

  void finish() {
    closed_ = true;
    detach();
    if (wants_frames_) impl_.frame_wanters -= 1;
    wants_frames_ = false;
    stuck_timer_.cancel();
    impl_.remove(this);
  }

  websocket::stream<beast::tcp_stream> ws_;
  WebServer::Impl& impl_;
  net::steady_timer stuck_timer_;
  beast::flat_buffer in_;
  size_t message_bytes_ = 0;
  bool oversized_ = false;
  std::uint64_t messages_ = 0, writes_ = 0;
  bool reading_ = false, writing_ = false, closed_ = false, stuck_armed_ = false, close_after_write_ = false;
  websocket::close_code close_code_ = websocket::close_code::normal;
  std::deque<Out> replies_;
  Out current_;
  size_t calls_in_flight_ = 0;
  std::atomic<bool> wake_posted_{false};

  std::mutex sub_mutex_;  // sub_ is set on the strand and cleared from any thread (detach)
  std::shared_ptr<server::Subscription> sub_;
  bool objects_ = false, touches_ = false, layout_ = false;
  std::string subscribe_id_;

  bool wants_frames_ = false, want_depth_ = false, want_color_ = false, want_ir_ = false, frames_sent_ = false;
  double frame_period_s_ = 0;
  Clock::time_point last_frame_{};
  std::shared_ptr<const std::string> depth_, color_, ir_;  // the latest frame's messages not sent yet
};

// One HTTP connection: requests in order, static files, or the upgrade to /ws.
class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket&& socket, WebServer::Impl& impl) : stream_(std::move(socket)), impl_(impl) {}
  void run() {
    net::dispatch(stream_.get_executor(), beast::bind_front_handler(&HttpSession::read, shared_from_this()));
  }

 private:
  void read() {
    parser_.emplace();
    parser_->body_limit(impl_.cfg.max_http_body_bytes);
    parser_->header_limit(16 * 1024);
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&HttpSession::on_read, shared_from_this()));
  }

  void on_read(beast::error_code ec, size_t) {
    if (ec == http::error::end_of_stream) {
      stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
      return;
    }
    if (ec) {
      if (ec == http::error::body_limit || ec == http::error::header_limit)
        send(text_response(http::status::payload_too_large, "request too large", 11, false));
      return;
    }
    http::request<http::string_body> req = parser_->release();
    AccessRequest ar;
    ar.host = std::string(req[http::field::host]);
    if (req.find(http::field::origin) != req.end()) ar.origin = std::string(req[http::field::origin]);
    ar.authorization = std::string(req[http::field::authorization]);
    ar.cookie = std::string(req[http::field::cookie]);
    ar.target = std::string(req.target());
    const AccessDecision d = check_access(ar, impl_.policy);
    if (!d.ok) return send(text_response(static_cast<http::status>(d.http_status), d.reason + "\n", req.version(), false));
    const std::optional<std::string> path = safe_path(std::string_view(req.target().data(), req.target().size()));
    if (websocket::is_upgrade(req)) {
      if (!path || *path != "/ws") return send(text_response(http::status::not_found, "the WebSocket is at /ws\n", req.version(), false));
      stream_.expires_never();
      std::make_shared<WsSession>(stream_.release_socket(), impl_)->run(std::move(req));
      return;
    }
    if (req.method() != http::verb::get && req.method() != http::verb::head)
      return send(text_response(http::status::method_not_allowed, "GET only: the API is on the WebSocket /ws\n", req.version(), req.keep_alive()));
    if (!path) return send(text_response(http::status::bad_request, "not a file path\n", req.version(), req.keep_alive()));
    send(file_response(*path, req, d.token_from_query));
  }

  http::response<http::string_body> text_response(http::status s, const std::string& body, unsigned version, bool keep_alive) const {
    http::response<http::string_body> res{s, version};
    res.set(http::field::server, "flowput");
    res.set(http::field::content_type, "text/plain; charset=utf-8");
    res.keep_alive(keep_alive);
    res.body() = body;
    res.prepare_payload();
    return res;
  }

  http::response<http::string_body> file_response(std::string path, const http::request<http::string_body>& req, bool set_cookie) const {
    if (path.back() == '/') path += "index.html";
    const std::filesystem::path file = impl_.cfg.root / path.substr(1);
    std::ifstream in(file, std::ios::binary);
    if (!in || std::filesystem::is_directory(file)) return text_response(http::status::not_found, "no file " + path + "\n", req.version(), req.keep_alive());
    std::string body((std::istreambuf_iterator<char>(in)), {});
    http::response<http::string_body> res{http::status::ok, req.version()};
    res.set(http::field::server, "flowput");
    res.set(http::field::content_type, mime_type(path));
    res.set(http::field::cache_control, "no-cache");
    res.set("X-Content-Type-Options", "nosniff");
    res.set("Content-Security-Policy",
            "default-src 'self'; img-src 'self' data: blob:; connect-src 'self'; style-src 'self' 'unsafe-inline'; frame-ancestors 'none'");
    if (set_cookie) res.set(http::field::set_cookie, "flowput_token=" + impl_.cfg.token + "; Path=/; HttpOnly; SameSite=Strict");
    res.keep_alive(req.keep_alive());
    if (req.method() == http::verb::head) {
      res.content_length(body.size());
    } else {
      res.body() = std::move(body);
      res.prepare_payload();
    }
    return res;
  }

  void send(http::response<http::string_body>&& res) {
    auto sp = std::make_shared<http::response<http::string_body>>(std::move(res));
    res_ = sp;
    http::async_write(stream_, *sp, [self = shared_from_this(), sp](beast::error_code ec, size_t) {
      if (ec) return;
      if (sp->need_eof()) {
        beast::error_code e;
        self->stream_.socket().shutdown(tcp::socket::shutdown_send, e);
        return;
      }
      self->res_.reset();
      self->read();
    });
  }

  beast::tcp_stream stream_;
  WebServer::Impl& impl_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::shared_ptr<void> res_;
};

}  // namespace

void WebServer::Impl::add(const std::shared_ptr<WsSession>& s) {
  std::lock_guard lock(sessions_mutex);
  sessions[s.get()] = s;
}

void WebServer::Impl::remove(const WsSession* s) {
  std::lock_guard lock(sessions_mutex);
  sessions.erase(s);
}

void WebServer::Impl::accept() {
  acceptor.async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
    if (stopping) return;
    if (!ec) {
      // Small messages go out at once (Nagle's wait for the last one's ACK would add up to the
      // peer's delayed-ACK time to an event).
      beast::error_code ignored;
      socket.set_option(tcp::no_delay(true), ignored);
      std::make_shared<HttpSession>(std::move(socket), *this)->run();
    }
    accept();
  });
}

// On the frame thread: only when a socket wants images and the rate allows, a copy of them
// (no encoding here: that runs on the endpoint's threads).
void WebServer::Impl::on_frame(const sensor::SensorFrame& f, const Pose& T_table_camera, std::int64_t frame, double time_s) {
  recorder->offer(f, T_table_camera);
  if (frame_wanters.load() <= 0 || stopping) return;
  const auto now = Clock::now();
  {
    std::lock_guard lock(frame_mutex);
    if (encoding || std::chrono::duration<double>(now - last_copy).count() < 0.95 / cfg.max_frame_rate_hz) return;
    last_copy = now;
    encoding = true;
  }
  auto copy = std::make_shared<FrameCopy>();
  copy->frame = frame;
  copy->time_s = time_s;
  copy->camera = f.camera;
  copy->T_table_camera = T_table_camera;
  copy->depth = f.depth;
  copy->color = f.color;
  copy->ir = f.ir;
  net::post(ioc, [this, copy] {
    const std::shared_ptr<const FrameSet> set = encode_frames(*copy, cfg.jpeg_quality);
    {
      std::lock_guard lock(frame_mutex);
      encoding = false;
    }
    deliver(set);
  });
}

void WebServer::Impl::deliver(const std::shared_ptr<const FrameSet>& set) {
  std::vector<std::shared_ptr<WsSession>> live;
  {
    std::lock_guard lock(sessions_mutex);
    for (const auto& [p, w] : sessions)
      if (auto s = w.lock()) live.push_back(std::move(s));
  }
  for (const auto& s : live) s->offer_frames(set);
}

WebServer::WebServer(server::Runtime& runtime, server::GrpcServer& grpc, WebServerConfig cfg) {
  const std::string where = "--http " + cfg.listen;
  const auto colon = cfg.listen.rfind(':');
  if (colon == std::string::npos) throw InputError(where, "expects HOST:PORT");
  if (!server::is_loopback(cfg.listen) && cfg.token.empty())
    throw InputError(where, "serving beyond this machine needs a token (--token T) that every page and socket must carry");
  if (cfg.root.empty()) cfg.root = default_web_root();
  if (!std::filesystem::exists(cfg.root / "index.html"))
    throw InputError(where, "no web files at " + cfg.root.string() + " (index.html is missing: build the flowput_web_files target, or set FLOWPUT_WEB_ROOT)");
  impl_ = std::make_unique<Impl>(runtime, grpc, std::move(cfg));
  Impl& m = *impl_;
  std::string host = m.cfg.listen.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[') host = host.substr(1, host.size() - 2);
  if (host == "localhost") host = "127.0.0.1";
  int port = 0;
  try {
    port = std::stoi(m.cfg.listen.substr(colon + 1));
  } catch (const std::exception&) {
    throw InputError(where, "the port is not a number");
  }
  if (port < 0 || port > 65535) throw InputError(where, "the port must be 0..65535");
  beast::error_code ec;
  const auto addr = net::ip::make_address(host, ec);
  if (ec) throw InputError(where, "not an IP address: " + host + " (give e.g. 127.0.0.1 or 0.0.0.0)");
  const tcp::endpoint ep(addr, static_cast<unsigned short>(port));
  m.acceptor.open(ep.protocol(), ec);
  if (!ec) m.acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) m.acceptor.bind(ep, ec);
  if (!ec) m.acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) throw InputError(where, "cannot listen there: " + ec.message());
  m.port = m.acceptor.local_endpoint().port();
  m.bound_host = addr.is_v6() ? "[" + addr.to_string() + "]" : addr.to_string();
  m.policy.token = m.cfg.token;
  m.policy.loopback = server::is_loopback(m.cfg.listen);
  m.policy.port = m.port;
  m.policy.allowed_origins = m.cfg.allowed_origins;
  m.recorder = std::make_unique<Recorder>(RecorderConfig{m.cfg.record_dir, 30, m.cfg.record_max_seconds}, recording_info(runtime));
  runtime.set_frame_observer([&m](const sensor::SensorFrame& f, const Pose& T, std::int64_t frame, double t) { m.on_frame(f, T, frame, t); });
  m.accept();
  for (int i = 0; i < std::max(1, m.cfg.threads); ++i) m.threads.emplace_back([&m] { m.ioc.run(); });
}

WebServer::~WebServer() { shutdown(); }

int WebServer::port() const { return impl_->port; }

std::string WebServer::address() const { return impl_->bound_host + ":" + std::to_string(impl_->port); }

size_t WebServer::sockets() const {
  std::lock_guard lock(impl_->sessions_mutex);
  return impl_->sessions.size();
}

void WebServer::shutdown() {
  if (!impl_ || impl_->stopping.exchange(true)) return;
  Impl& m = *impl_;
  m.rt.set_frame_observer({});
  if (m.recorder) m.recorder->stop();  // a recording running is completed as a readable scene
  net::post(m.ioc, [&m] {
    beast::error_code ec;
    m.acceptor.close(ec);
  });
  std::vector<std::shared_ptr<WsSession>> live;
  {
    std::lock_guard lock(m.sessions_mutex);
    for (const auto& [p, w] : m.sessions)
      if (auto s = w.lock()) live.push_back(std::move(s));
  }
  for (const auto& s : live) s->close_from_outside();
  live.clear();
  {
    std::unique_lock lock(m.calls_mutex);
    for (grpc::ClientContext* c : m.calls) c->TryCancel();
    if (!m.calls_cv.wait_for(lock, std::chrono::seconds(5), [&] { return m.calls.empty(); }))
      std::fprintf(stderr, "flowput serve: web calls still in flight at shutdown\n");
  }
  // The sockets' close handshakes, briefly; then everything stops.
  const auto until = Clock::now() + std::chrono::milliseconds(500);
  while (Clock::now() < until) {
    {
      std::lock_guard lock(m.sessions_mutex);
      if (m.sessions.empty()) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  m.ioc.stop();
  for (std::thread& t : m.threads) t.join();
  m.threads.clear();
  // Sessions still alive hold nothing of the bus now (closed_from_outside detached them).
  std::lock_guard lock(m.sessions_mutex);
  for (const auto& [p, w] : m.sessions)
    if (auto s = w.lock()) s->detach();
}

}  // namespace flowput::web
