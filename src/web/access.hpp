#pragma once
// Who may use the web endpoint (docs/WEB.md "Security"): the rules of the gRPC API's --token
// and a browser's same-origin rule, as pure functions of a request's headers.
//
//  1. Host: on a loopback address the request's Host must name this machine (localhost,
//     127.x.x.x, [::1]) at the bound port, so a page of another site whose name was made to point
//     at 127.0.0.1 (DNS rebinding) is refused.
//  2. Origin: when the request has one (a browser sends it with every WebSocket handshake and
//     every cross-origin request), it must be this server's own origin, http://<Host>, or one of
//     `allowed_origins`: a page from another origin is refused.
//  3. Token: when the server has one (required off loopback, as for gRPC), the request must carry
//     it: "Authorization: Bearer T", the cookie flowput_token=T (set on the first page load that
//     carried it), or ?token=T in the URL. Compared in constant time.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace flowput::web {

struct AccessPolicy {
  std::string token;                          // empty: none needed
  bool loopback = true;                       // the endpoint listens on loopback only
  int port = 0;                               // the bound port
  std::vector<std::string> allowed_origins;   // besides the server's own, e.g. "http://table.local:8080"
};

struct AccessRequest {
  std::string host;                           // the Host header
  std::optional<std::string> origin;          // the Origin header, when present
  std::string authorization;                  // the Authorization header
  std::string cookie;                         // the Cookie header
  std::string target;                         // the request target ("/path?query")
};

struct AccessDecision {
  bool ok = false;
  int http_status = 403;                      // 401 without the token, 403 for host or origin
  std::string reason;
  bool token_from_query = false;              // the token came in the URL: set the cookie
};

AccessDecision check_access(const AccessRequest& r, const AccessPolicy& p);

// Constant time in the length of `want`.
bool same_token(std::string_view given, std::string_view want);
// The value of `name` in the query of `target` (percent-decoded), nullopt when absent.
std::optional<std::string> query_value(std::string_view target, std::string_view name);
// The target's path without the query, nullopt when it is not a plain path (no "..", no
// backslash, no NUL, only [A-Za-z0-9._/-]).
std::optional<std::string> safe_path(std::string_view target);

}  // namespace flowput::web
