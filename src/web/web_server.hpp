#pragma once
// `flowput serve --http HOST:PORT` (docs/WEB.md): HTTP and WebSocket in the server process,
// with Boost.Beast.
//
//   GET /...      the static files of `root` (the inspector, flowput.js, the web apps): built and
//                 installed with the binary, nothing fetched from elsewhere
//   GET /ws       the WebSocket: JSON messages (json_api.hpp, docs/API.md "Web socket"). Events
//                 come from the server's own event bus (one subscription per socket, the same
//                 sequence numbers and drop rules as Events/Subscribe); calls go to the gRPC
//                 services through an in-process channel (the same handlers, checks and token);
//                 images of the latest frames (depth, colour) come as binary messages at a
//                 reduced rate, only to sockets that asked for them.
//
// Access (access.hpp): loopback by default; an address beyond it needs the token; the Host and
// Origin headers are checked. Beast stays inside web_server.cpp: this header is light.
//
// Thread safety: construct, then shutdown() from any thread; the endpoint runs on its own threads.
#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace flowput::server {
class Runtime;
class GrpcServer;
}  // namespace flowput::server

namespace flowput::web {

struct WebServerConfig {
  std::string listen = "127.0.0.1:8080";     // host:port; port 0 picks a free one (see port())
  std::string token;                          // the gRPC API's --token: required off loopback, checked when set
  std::filesystem::path root;                 // the static files; empty: default_web_root()
  std::vector<std::string> allowed_origins;   // page origins allowed besides the server's own
  size_t max_message_bytes = 24u << 20;       // bytes of one message from a client (a 16 MiB image in base64 fits)
  size_t max_http_body_bytes = 64u << 10;     // bytes of an HTTP request body (the API is on the socket)
  size_t max_waiting = 64;                    // replies waiting to be sent plus calls in flight, per socket: beyond, the socket is not read until some are sent
  double max_frame_rate_hz = 15;              // images (depth, colour) sent per second at most, per socket
  int jpeg_quality = 80;                      // 0..100, the colour image's JPEG
  double cancel_dropped_after_s = 2.0;        // seconds: a dropped socket still stuck in a write is closed
  double call_timeout_s = 30;                 // seconds a call may take
  int threads = 2;                            // the endpoint's I/O threads
  std::filesystem::path record_dir;           // the socket's `record` writes DIR/NAME (recorder.hpp); empty: recording is off (`serve --record-dir`)
  double record_max_seconds = 600;            // seconds of source time one recording takes at most
};

// The static files built with the binary (the build tree's web/), or FLOWPUT_WEB_ROOT when set.
std::filesystem::path default_web_root();

class WebServer {
 public:
  // Starts serving. Throws InputError("--http ADDR", ...) when the address cannot be bound, is
  // not loopback and no token is given, or the root has no index.html.
  WebServer(server::Runtime& runtime, server::GrpcServer& grpc, WebServerConfig cfg);
  ~WebServer();
  WebServer(const WebServer&) = delete;
  WebServer& operator=(const WebServer&) = delete;

  int port() const;
  std::string address() const;  // host:port as bound
  size_t sockets() const;       // WebSocket clients now
  // Closes every connection and stops; idempotent. Call before the GrpcServer shuts down.
  void shutdown();

  struct Impl;  // web_server.cpp's (public only so that its sessions can name it)

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace flowput::web
