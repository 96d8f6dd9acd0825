#include "web/access.hpp"

#include <cctype>

namespace flowput::web {

namespace {

// "host:port" → host and port; [v6]:port too.
bool split_host(std::string_view hp, std::string& host, int& port) {
  std::string_view h = hp, p;
  if (!hp.empty() && hp.front() == '[') {
    const auto close = hp.find(']');
    if (close == std::string_view::npos) return false;
    h = hp.substr(0, close + 1);
    if (close + 1 < hp.size()) {
      if (hp[close + 1] != ':') return false;
      p = hp.substr(close + 2);
    }
  } else if (const auto c = hp.rfind(':'); c != std::string_view::npos) {
    h = hp.substr(0, c);
    p = hp.substr(c + 1);
  }
  host.assign(h);
  for (char& ch : host) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  port = 80;
  if (!p.empty()) {
    port = 0;
    for (char ch : p) {
      if (!std::isdigit(static_cast<unsigned char>(ch)) || port > 65535) return false;
      port = port * 10 + (ch - '0');
    }
  }
  return !host.empty();
}

bool loopback_name(const std::string& host) {
  if (host == "localhost" || host == "[::1]") return true;
  if (host.rfind("127.", 0) != 0) return false;
  int dots = 0;
  for (char c : host) {
    if (c == '.') ++dots;
    else if (!std::isdigit(static_cast<unsigned char>(c))) return false;
  }
  return dots == 3;
}

std::optional<std::string> cookie_value(std::string_view cookies, std::string_view name) {
  size_t i = 0;
  while (i < cookies.size()) {
    while (i < cookies.size() && (cookies[i] == ' ' || cookies[i] == ';')) ++i;
    const size_t end = std::min(cookies.find(';', i), cookies.size());
    const std::string_view kv = cookies.substr(i, end - i);
    const auto eq = kv.find('=');
    if (eq != std::string_view::npos && kv.substr(0, eq) == name) return std::string(kv.substr(eq + 1));
    i = end;
  }
  return std::nullopt;
}

}  // namespace

bool same_token(std::string_view given, std::string_view want) {
  unsigned diff = given.size() == want.size() ? 0u : 1u;
  for (size_t i = 0; i < want.size(); ++i) diff |= static_cast<unsigned>(static_cast<unsigned char>(i < given.size() ? given[i] : 0) ^ static_cast<unsigned char>(want[i]));
  return diff == 0;
}

std::optional<std::string> query_value(std::string_view target, std::string_view name) {
  const auto q = target.find('?');
  if (q == std::string_view::npos) return std::nullopt;
  std::string_view query = target.substr(q + 1);
  while (!query.empty()) {
    const size_t amp = std::min(query.find('&'), query.size());
    const std::string_view kv = query.substr(0, amp);
    const auto eq = kv.find('=');
    if (kv.substr(0, eq) == name) {
      std::string out;
      const std::string_view v = eq == std::string_view::npos ? std::string_view{} : kv.substr(eq + 1);
      for (size_t i = 0; i < v.size(); ++i) {
        if (v[i] == '%' && i + 2 < v.size() + 0 && std::isxdigit(static_cast<unsigned char>(v[i + 1])) && std::isxdigit(static_cast<unsigned char>(v[i + 2]))) {
          out += static_cast<char>(std::stoi(std::string(v.substr(i + 1, 2)), nullptr, 16));
          i += 2;
        } else {
          out += v[i] == '+' ? ' ' : v[i];
        }
      }
      return out;
    }
    query = amp < query.size() ? query.substr(amp + 1) : std::string_view{};
  }
  return std::nullopt;
}

std::optional<std::string> safe_path(std::string_view target) {
  const std::string_view path = target.substr(0, target.find('?'));
  if (path.empty() || path.front() != '/') return std::nullopt;
  for (char c : path)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '/' || c == '-')) return std::nullopt;
  if (path.find("..") != std::string_view::npos || path.find("//") != std::string_view::npos) return std::nullopt;
  return std::string(path);
}

AccessDecision check_access(const AccessRequest& r, const AccessPolicy& p) {
  AccessDecision d;
  std::string host;
  int port = 0;
  if (!split_host(r.host, host, port)) {
    d.reason = "no usable Host header ('" + r.host + "')";
    return d;
  }
  if (p.loopback && (!loopback_name(host) || port != p.port)) {
    d.reason = "Host '" + r.host + "' is not this server (it serves loopback only: localhost:" + std::to_string(p.port) + ")";
    return d;
  }
  if (r.origin) {
    bool ok = *r.origin == "http://" + r.host;
    for (const std::string& o : p.allowed_origins) ok |= *r.origin == o;
    if (!ok) {
      d.reason = "a page from another origin (" + *r.origin + ") may not use this server (its origin is http://" + r.host + ")";
      return d;
    }
  }
  if (!p.token.empty()) {
    bool ok = false;
    if (r.authorization.rfind("Bearer ", 0) == 0) ok = same_token(r.authorization.substr(7), p.token);
    if (!ok)
      if (const auto c = cookie_value(r.cookie, "flowput_token")) ok = same_token(*c, p.token);
    if (!ok)
      if (const auto q = query_value(r.target, "token")) d.token_from_query = ok = same_token(*q, p.token);
    if (!ok) {
      d.http_status = 401;
      d.reason = "this server needs its token: open the page as http://HOST:PORT/?token=T (or send \"Authorization: Bearer T\")";
      return d;
    }
  }
  d.ok = true;
  d.http_status = 200;
  return d;
}

}  // namespace flowput::web
