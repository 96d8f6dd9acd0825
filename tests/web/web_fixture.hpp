#pragma once
// The web tests' server: the simulated table (a toy car standing still, a hand the test drives)
// behind the gRPC API and the web endpoint on free loopback ports, and a JSON socket to it.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "sensor/sim_source.hpp"
#include "sim/scenario.hpp"
#include "server/grpc_server.hpp"
#include "server/runtime.hpp"
#include "web/web_server.hpp"
#include "ws_client.hpp"

namespace flowput::test {

using nlohmann::json;

std::string base64(const std::string& bytes);
std::string toy_car_ply_path();  // the shipped toy car as a PLY file (metres), written once per process
std::string shape_ply_path(const std::string& shape);  // any shipped shape likewise
sim::Scenario car_scenario(double x, double y, double yaw_deg);

struct WebServed {
  sensor::SimSource* sim = nullptr;
  std::unique_ptr<server::Runtime> rt;
  std::unique_ptr<server::GrpcServer> grpc;
  std::unique_ptr<web::WebServer> web;
  // The car at (car_x, car_y) metres on the table, yaw car_yaw_deg.
  explicit WebServed(web::WebServerConfig w = {}, const std::string& token = "", double car_x = 0.0, double car_y = 0.05, double car_yaw_deg = 0);
  WebServed(const sim::Scenario& scenario, web::WebServerConfig w, const std::string& token);
  // The scene's car registered from the shipped toy car (metres), waiting until it is tracked.
  bool register_and_track(const std::string& name, const std::string& ply, const std::string& regions_json = "", double timeout_s = 60);
  ~WebServed();
  int port() const { return web->port(); }
};

// A JSON client on the socket: calls by id, events kept in order as they come.
class JsonSocket {
 public:
  explicit JsonSocket(int port, const std::map<std::string, std::string>& headers = {});
  json hello;
  // Sends {"id": n, "call": method, "request": request} and returns the reply with that id
  // (response or error); throws on timeout.
  json call(const std::string& method, const json& request, double timeout_s = 30);
  json send_and_reply(const json& message, double timeout_s = 30);  // message gets a fresh id
  // The next message that is not an events batch (an error or reply), or null after the timeout.
  json next_other(double timeout_s);
  // Reads until `pred(event)` holds for an event (true) or the timeout (false).
  template <typename F>
  bool wait_event(F&& pred, double timeout_s);
  void send_raw(const std::string& text, bool binary = false) { ws_.send(text, binary); }
  std::vector<json> events;     // every event received, in order
  std::vector<WsMessage> binaries;  // binary messages received
  WsClient& ws() { return ws_; }

 private:
  bool pump(double timeout_s);  // one message into events / binaries / others_
  WsClient ws_;
  int next_id_ = 1;
  std::vector<json> others_;
};

template <typename F>
bool JsonSocket::wait_event(F&& pred, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  size_t seen = 0;
  while (true) {
    for (; seen < events.size(); ++seen)
      if (pred(events[seen])) return true;
    const double left = std::chrono::duration<double>(until - std::chrono::steady_clock::now()).count();
    if (left <= 0) return false;
    pump(left);
  }
}

}  // namespace flowput::test
