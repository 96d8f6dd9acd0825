#include "ws_client.hpp"

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <algorithm>
#include <chrono>
#include <deque>

namespace flowput::test {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

struct WsClient::Impl {
  net::io_context ioc;
  websocket::stream<beast::tcp_stream> ws{ioc};
  beast::flat_buffer buf;
  std::deque<WsMessage> got;
  bool reading = false, failed = false;

  void start_read() {
    if (reading || failed) return;
    reading = true;
    ws.async_read(buf, [this](beast::error_code ec, size_t) {
      reading = false;
      if (ec) {
        failed = true;
        return;
      }
      got.push_back({!ws.got_text(), beast::buffers_to_string(buf.data())});
      buf.consume(buf.size());
      start_read();
    });
  }
};

WsClient::WsClient(const std::string& host, int port, const std::string& target, const std::map<std::string, std::string>& headers, double timeout_s)
    : impl_(std::make_unique<Impl>()) {
  tcp::resolver resolver(impl_->ioc);
  const auto results = resolver.resolve(host, std::to_string(port));
  beast::get_lowest_layer(impl_->ws).expires_after(std::chrono::milliseconds(static_cast<long>(timeout_s * 1000)));
  beast::get_lowest_layer(impl_->ws).connect(results);
  impl_->ws.set_option(websocket::stream_base::decorator([headers](websocket::request_type& req) {
    for (const auto& [k, v] : headers) req.set(k, v);
  }));
  impl_->ws.read_message_max(64u << 20);
  websocket::response_type res;
  beast::error_code ec;
  std::string host_header = host + ":" + std::to_string(port);
  if (const auto it = headers.find("Host"); it != headers.end()) host_header = it->second;
  impl_->ws.handshake(res, host_header, target, ec);
  if (ec == websocket::error::upgrade_declined) {
    // Beast does not hand back the refusal: the same upgrade request once more by hand, for its status.
    std::map<std::string, std::string> h = headers;
    h["Connection"] = "Upgrade";
    h["Upgrade"] = "websocket";
    h["Sec-WebSocket-Version"] = "13";
    h["Sec-WebSocket-Key"] = "dGhlIHNhbXBsZSBub25jZQ==";
    const HttpResult r = http_get(host, port, target, h);
    throw HandshakeRefused(r.status, "refused: " + std::to_string(r.status) + " " + r.body);
  }
  if (ec) throw std::runtime_error("handshake failed: " + ec.message());
  beast::get_lowest_layer(impl_->ws).expires_never();
}

WsClient::~WsClient() {
  beast::error_code ec;
  beast::get_lowest_layer(impl_->ws).socket().close(ec);
}

void WsClient::send(const std::string& text, bool binary) {
  impl_->ws.binary(binary);
  bool done = false;
  beast::error_code result;
  impl_->ws.async_write(net::buffer(text), [&](beast::error_code ec, size_t) {
    done = true;
    result = ec;
  });
  impl_->start_read();
  impl_->ioc.restart();
  while (!done && impl_->ioc.run_one_for(std::chrono::seconds(10))) {
  }
  if (!done) throw std::runtime_error("write timed out");
  if (result) throw std::runtime_error("write failed: " + result.message());
}

std::optional<WsMessage> WsClient::read(double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<long>(timeout_s * 1000));
  impl_->start_read();
  impl_->ioc.restart();
  while (impl_->got.empty() && !impl_->failed) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= until) break;
    impl_->ioc.run_one_for(until - now);
  }
  if (impl_->got.empty()) return std::nullopt;
  WsMessage m = std::move(impl_->got.front());
  impl_->got.pop_front();
  return m;
}

bool WsClient::open() const { return !impl_->failed; }

HttpResult http_get(const std::string& host, int port, const std::string& target, const std::map<std::string, std::string>& headers) {
  net::io_context ioc;
  beast::tcp_stream stream(ioc);
  tcp::resolver resolver(ioc);
  stream.connect(resolver.resolve(host, std::to_string(port)));
  http::request<http::empty_body> req{http::verb::get, target, 11};
  req.set(http::field::host, host + ":" + std::to_string(port));
  for (const auto& [k, v] : headers) req.set(k, v);
  http::write(stream, req);
  beast::flat_buffer buf;
  http::response<http::string_body> res;
  http::read(stream, buf, res);
  HttpResult out;
  out.status = static_cast<int>(res.result_int());
  out.body = res.body();
  for (const auto& f : res) {
    std::string name(f.name_string());
    std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    out.headers[name] = std::string(f.value());
  }
  beast::error_code ec;
  stream.socket().shutdown(tcp::socket::shutdown_both, ec);
  return out;
}

}  // namespace flowput::test
