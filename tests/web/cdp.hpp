#pragma once
// A headless Chromium driven over the DevTools protocol (CDP) for the browser tests: launched
// with --remote-debugging-port=0 and its own profile directory, its DevTools address read from
// its stderr, each page spoken to over its own WebSocket (ws_client.hpp).
#include <nlohmann/json.hpp>

#include <memory>
#include <optional>
#include <string>

#include "ws_client.hpp"

namespace flowput::test {

// The chromium binary (Debian's `chromium`), or nullopt when it is not installed.
std::optional<std::string> find_chromium();
// Standard base64 → bytes.
std::string unbase64(const std::string& text);

class CdpPage {
 public:
  CdpPage(int port, const std::string& target_id, int width, int height);
  // One CDP command; its result (throws with the error's message).
  nlohmann::json send(const std::string& method, const nlohmann::json& params = nlohmann::json::object(), double timeout_s = 30);
  void navigate(const std::string& url);
  void bring_to_front();
  // The value of a JavaScript expression (promises awaited); throws on an exception.
  nlohmann::json eval(const std::string& expression);
  // Polls `expression` every 50 ms until it is truthy; false after the timeout.
  bool wait_for(const std::string& expression, double timeout_s);
  std::string screenshot_png();

 private:
  WsClient ws_;
  int next_id_ = 1;
};

class Chromium {
 public:
  explicit Chromium(const std::string& binary);  // throws when it does not start
  ~Chromium();
  std::unique_ptr<CdpPage> new_page(int width = 1400, int height = 1000);

 private:
  int pid_ = -1;
  int port_ = 0;
  std::string profile_;
  std::unique_ptr<WsClient> browser_;
  int next_id_ = 1;
};

}  // namespace flowput::test
