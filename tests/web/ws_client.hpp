#pragma once
// A small WebSocket and HTTP client for the web tests (Boost.Beast inside ws_client.cpp only):
// the test side of flowput serve --http, and the DevTools protocol's socket of a headless
// Chromium (cdp.hpp).
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

namespace flowput::test {

// The handshake was refused: the HTTP status the server answered with.
class HandshakeRefused : public std::runtime_error {
 public:
  HandshakeRefused(int s, const std::string& what) : std::runtime_error(what), status(s) {}
  int status;
};

struct WsMessage {
  bool binary = false;
  std::string data;
};

class WsClient {
 public:
  // Connects to ws://host:port + target with the given extra headers (Origin, Authorization, ...).
  // Throws HandshakeRefused with the server's status, std::runtime_error for anything else.
  WsClient(const std::string& host, int port, const std::string& target, const std::map<std::string, std::string>& headers = {},
           double timeout_s = 10);
  ~WsClient();
  void send(const std::string& text, bool binary = false);
  // The next message, or nullopt after `timeout_s` (a read still pending carries on in the next call).
  std::optional<WsMessage> read(double timeout_s);
  bool open() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct HttpResult {
  int status = 0;
  std::string body;
  std::map<std::string, std::string> headers;  // lower-case names
};
// GET http://host:port + target with the given headers (Host defaults to host:port).
HttpResult http_get(const std::string& host, int port, const std::string& target, const std::map<std::string, std::string>& headers = {});

}  // namespace flowput::test
