#include "web_fixture.hpp"

#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "io/mesh_io.hpp"
#include "sim/scenario.hpp"
#include "sim/shapes.hpp"

namespace fs = std::filesystem;

namespace flowput::test {

std::string base64(const std::string& bytes) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8) | static_cast<unsigned char>(bytes[i + 2]);
    out += t[v >> 18], out += t[(v >> 12) & 63], out += t[(v >> 6) & 63], out += t[v & 63];
  }
  if (i + 1 == bytes.size()) {
    const unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    out += t[v >> 18], out += t[(v >> 12) & 63], out += "==";
  } else if (i + 2 == bytes.size()) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8);
    out += t[v >> 18], out += t[(v >> 12) & 63], out += t[(v >> 6) & 63], out += '=';
  }
  return out;
}

std::string shape_ply_path(const std::string& shape) {
  const fs::path p = fs::temp_directory_path() / ("flowput_web_test_" + shape + "_" + std::to_string(::getpid()) + ".ply");
  if (!fs::exists(p)) save_ply(p.string(), sim::make_shape(shape));
  return p.string();
}

std::string toy_car_ply_path() { return shape_ply_path("toy_car"); }

sim::Scenario car_scenario(double x, double y, double yaw_deg) {
  const std::string yaml = "name: web_test\nframes: 100000\ntable: {size: [1.6, 1.0], base: wood}\nobjects:\n  - name: car\n    model: toy_car\n    pose: [" +
                           std::to_string(x) + ", " + std::to_string(y) + ", " + std::to_string(yaw_deg) +
                           "]\nhands:\n  - {name: right, side: south, touches: [{target: table, top: [0.3, -0.2], start: 100000}]}\n";
  return sim::parse_scenario(yaml, "web_test.yaml", fs::temp_directory_path());
}

WebServed::WebServed(web::WebServerConfig w, const std::string& token, double car_x, double car_y, double car_yaw_deg)
    : WebServed(car_scenario(car_x, car_y, car_yaw_deg), std::move(w), token) {}

bool WebServed::register_and_track(const std::string& name, const std::string& ply, const std::string& regions_json, double timeout_s) {
  server::ModelRequest r;
  r.name = name;
  r.mesh_path = ply;
  r.unit = "m";
  r.regions_json = regions_json;
  rt->register_model(r);
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < until) {
    for (const server::ObjectInfo& o : rt->tracked_objects())
      if (o.model_name == name) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

WebServed::WebServed(const sim::Scenario& scenario, web::WebServerConfig w, const std::string& token) {
  auto src = std::make_unique<sensor::SimSource>(scenario);
  sim = src.get();
  rt = std::make_unique<server::Runtime>(std::move(src));
  rt->start();
  server::GrpcServerConfig g;
  g.listen = "127.0.0.1:0";
  g.token = token;
  grpc = std::make_unique<server::GrpcServer>(*rt, g);
  if (w.listen == web::WebServerConfig{}.listen) w.listen = "127.0.0.1:0";
  w.token = token;
  w.root = FLOWPUT_WEB_BUILD_DIR;
  web = std::make_unique<web::WebServer>(*rt, *grpc, w);
}

WebServed::~WebServed() {
  web->shutdown();
  grpc->shutdown();
  rt->stop();
}

JsonSocket::JsonSocket(int port, const std::map<std::string, std::string>& headers) : ws_("127.0.0.1", port, "/ws", headers) {
  const auto m = ws_.read(10);
  if (!m) throw std::runtime_error("no hello from the server");
  hello = json::parse(m->data);
}

bool JsonSocket::pump(double timeout_s) {
  const auto m = ws_.read(timeout_s);
  if (!m) return false;
  if (m->binary) {
    binaries.push_back(*m);
    return true;
  }
  json j = json::parse(m->data);
  if (j.contains("events"))
    for (json& e : j["events"]) events.push_back(std::move(e));
  else
    others_.push_back(std::move(j));
  return true;
}

json JsonSocket::next_other(double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (others_.empty()) {
    const double left = std::chrono::duration<double>(until - std::chrono::steady_clock::now()).count();
    if (left <= 0 || (!pump(left) && !ws_.open())) break;
  }
  if (others_.empty()) return nullptr;
  json j = std::move(others_.front());
  others_.erase(others_.begin());
  return j;
}

json JsonSocket::send_and_reply(const json& message, double timeout_s) {
  json m = message;
  const int id = next_id_++;
  m["id"] = id;
  ws_.send(m.dump());
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (true) {
    for (size_t i = 0; i < others_.size(); ++i)
      if (others_[i].contains("id") && others_[i]["id"] == id) {
        json j = std::move(others_[i]);
        others_.erase(others_.begin() + static_cast<std::ptrdiff_t>(i));
        return j;
      }
    const double left = std::chrono::duration<double>(until - std::chrono::steady_clock::now()).count();
    if (left <= 0) throw std::runtime_error("no reply to " + message.dump().substr(0, 200));
    pump(left);
  }
}

json JsonSocket::call(const std::string& method, const json& request, double timeout_s) {
  return send_and_reply({{"call", method}, {"request", request}}, timeout_s);
}

}  // namespace flowput::test
