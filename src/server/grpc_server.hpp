#pragma once
// The gRPC API (proto/flowput/v1/*.proto) served over a Runtime. The generated code stays inside
// grpc_server.cpp: this header is light.
//
// Served: Models (RegisterModel with touch regions, ListModels), Events (Subscribe: objects,
// touches), Status (GetStatus,
// RestartSource), Simulation (with a sim: source). Answered UNIMPLEMENTED with the missing module
// named: Elements, ObjectContent, Surface (not_served_rpcs()).
//
// Security: listens on loopback unless told otherwise; any other address needs a token, which
// every call must then carry as metadata "authorization: Bearer <token>" (UNAUTHENTICATED
// otherwise). A token given on loopback is checked as well. The channel is not encrypted.
//
// Requests: one larger than max_message_bytes is refused (RESOURCE_EXHAUSTED) before its handler
// runs and counted in the status (see transport_max_message_bytes for the limit of what is seen).
//
// Thread safety: construct, then shutdown() from any thread; the handlers run on gRPC's threads.
#include <memory>
#include <string>
#include <vector>

#include "server/runtime.hpp"

namespace grpc {
class Channel;
}

namespace flowput::server {

struct GrpcServerConfig {
  std::string listen = "127.0.0.1:50151";  // host:port; port 0 picks a free one (see port())
  std::string token;                        // required off loopback; checked on every call when set
  size_t max_message_bytes = (64u << 20) + (1u << 20);  // bytes of one request (a 64 MiB mesh and the rest)
  // bytes: gRPC's own receive limit (at least max_message_bytes). A request above max_message_bytes
  // and within this is read, refused with RESOURCE_EXHAUSTED naming both sizes, and counted
  // (GetStatus requests_too_large); one above this gRPC's transport refuses before the server sees it.
  size_t transport_max_message_bytes = 256u << 20;
  double cancel_dropped_after_s = 2.0;      // seconds: a dropped client whose stream is still blocked in a write is cancelled
};

// Whether host:port names this machine only (127.0.0.0/8, localhost, [::1]).
bool is_loopback(const std::string& listen);

// "Service/Rpc: what is missing" for each RPC this server answers UNIMPLEMENTED.
std::vector<std::string> not_served_rpcs();

class GrpcServer {
 public:
  // Starts serving. Throws InputError("--listen ADDR", ...) when the address cannot be bound or is
  // not loopback and no token is given.
  GrpcServer(Runtime& runtime, GrpcServerConfig cfg);
  ~GrpcServer();
  GrpcServer(const GrpcServer&) = delete;
  GrpcServer& operator=(const GrpcServer&) = delete;

  int port() const;
  // A channel to these services inside this process (no socket): the web endpoint's JSON calls
  // go through it, so they meet the same handlers, checks and token as gRPC's clients.
  std::shared_ptr<grpc::Channel> in_process_channel();
  std::string address() const;  // host:port as bound
  // Ends every call (streams end with UNAVAILABLE) and stops serving; idempotent.
  void shutdown();
  void wait();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace flowput::server
