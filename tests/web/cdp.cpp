#include "cdp.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <regex>
#include <stdexcept>
#include <thread>

namespace fs = std::filesystem;
using nlohmann::json;

namespace flowput::test {

std::optional<std::string> find_chromium() {
  for (const char* p : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (fs::exists(p)) return std::string(p);
  return std::nullopt;
}

std::string unbase64(const std::string& text) {
  std::string out;
  unsigned v = 0;
  int bits = 0;
  for (char c : text) {
    int d;
    if (c >= 'A' && c <= 'Z') d = c - 'A';
    else if (c >= 'a' && c <= 'z') d = c - 'a' + 26;
    else if (c >= '0' && c <= '9') d = c - '0' + 52;
    else if (c == '+') d = 62;
    else if (c == '/') d = 63;
    else continue;
    v = (v << 6) | static_cast<unsigned>(d);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out += static_cast<char>((v >> bits) & 0xFF);
    }
  }
  return out;
}

Chromium::Chromium(const std::string& binary) {
  profile_ = (fs::temp_directory_path() / ("flowput_web_chromium_" + std::to_string(::getpid()))).string();
  fs::create_directories(profile_);
  int err[2];
  if (pipe(err) != 0) throw std::runtime_error("pipe");
  pid_ = fork();
  if (pid_ == 0) {
    dup2(err[1], 2);
    const int devnull = open("/dev/null", O_RDWR);
    dup2(devnull, 0);
    dup2(devnull, 1);
    close(err[0]);
    const std::string dir = "--user-data-dir=" + profile_;
    execl(binary.c_str(), binary.c_str(), "--headless=new", "--remote-debugging-port=0", dir.c_str(), "--no-sandbox", "--disable-gpu",
          "--no-first-run", "--no-default-browser-check", "--disable-extensions", "--disable-background-networking", "--mute-audio",
          "--disable-background-timer-throttling", "--disable-renderer-backgrounding", "--disable-backgrounding-occluded-windows",
          "about:blank", static_cast<char*>(nullptr));
    _exit(127);
  }
  close(err[1]);
  // "DevTools listening on ws://127.0.0.1:PORT/devtools/browser/ID" on stderr.
  std::string text, url;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  const std::regex re("DevTools listening on (ws://[^\\s]+)");
  while (url.empty() && std::chrono::steady_clock::now() < until) {
    pollfd p{err[0], POLLIN, 0};
    if (poll(&p, 1, 200) <= 0) continue;
    char buf[4096];
    const ssize_t n = read(err[0], buf, sizeof buf);
    if (n <= 0) break;
    text.append(buf, static_cast<size_t>(n));
    std::smatch m;
    if (std::regex_search(text, m, re)) url = m[1];
  }
  // Keep draining stderr so chromium never blocks on it.
  std::thread([fd = err[0]] {
    char buf[4096];
    while (read(fd, buf, sizeof buf) > 0) {
    }
    close(fd);
  }).detach();
  if (url.empty()) throw std::runtime_error("chromium did not start: " + text.substr(0, 2000));
  const std::regex addr("ws://([^:/]+):([0-9]+)(/.*)");
  std::smatch m;
  std::regex_match(url, m, addr);
  port_ = std::stoi(m[2]);
  browser_ = std::make_unique<WsClient>(m[1], port_, m[3]);
}

Chromium::~Chromium() {
  browser_.reset();
  if (pid_ > 0) {
    kill(pid_, SIGTERM);
    int st = 0;
    for (int i = 0; i < 50 && waitpid(pid_, &st, WNOHANG) == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (waitpid(pid_, &st, WNOHANG) == 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, &st, 0);
    }
  }
  std::error_code ec;
  fs::remove_all(profile_, ec);
}

std::unique_ptr<CdpPage> Chromium::new_page(int width, int height) {
  const int id = next_id_++;
  browser_->send(json{{"id", id}, {"method", "Target.createTarget"}, {"params", {{"url", "about:blank"}}}}.dump());
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < until) {
    const auto m = browser_->read(1);
    if (!m) continue;
    const json j = json::parse(m->data);
    if (j.value("id", 0) == id) return std::make_unique<CdpPage>(port_, j["result"]["targetId"], width, height);
  }
  throw std::runtime_error("Target.createTarget: no answer");
}

CdpPage::CdpPage(int port, const std::string& target_id, int width, int height) : ws_("127.0.0.1", port, "/devtools/page/" + target_id) {
  send("Page.enable");
  send("Runtime.enable");
  send("Emulation.setDeviceMetricsOverride", {{"width", width}, {"height", height}, {"deviceScaleFactor", 1}, {"mobile", false}});
  // A page the test looks at is focused and in front: headless Chromium runs requestAnimationFrame for that one only.
  send("Emulation.setFocusEmulationEnabled", {{"enabled", true}});
}

void CdpPage::bring_to_front() { send("Page.bringToFront"); }

json CdpPage::send(const std::string& method, const json& params, double timeout_s) {
  const int id = next_id_++;
  ws_.send(json{{"id", id}, {"method", method}, {"params", params}}.dump());
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < until) {
    const auto m = ws_.read(0.5);
    if (!m) continue;
    const json j = json::parse(m->data);
    if (j.value("id", 0) != id) continue;  // events
    if (j.contains("error")) throw std::runtime_error(method + ": " + j["error"].dump());
    return j["result"];
  }
  throw std::runtime_error(method + ": no answer in " + std::to_string(timeout_s) + " s");
}

void CdpPage::navigate(const std::string& url) {
  send("Page.navigate", {{"url", url}});
  bring_to_front();
  wait_for("document.readyState === 'complete'", 30);
}

json CdpPage::eval(const std::string& expression) {
  const json r = send("Runtime.evaluate", {{"expression", expression}, {"returnByValue", true}, {"awaitPromise", true}});
  if (r.contains("exceptionDetails")) throw std::runtime_error("JavaScript: " + r["exceptionDetails"].dump().substr(0, 500));
  return r["result"].value("value", json());
}

bool CdpPage::wait_for(const std::string& expression, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (true) {
    try {
      const json v = eval("Boolean(" + expression + ")");
      if (v.is_boolean() && v.get<bool>()) return true;
    } catch (const std::runtime_error&) {
      // the page is between documents
    }
    if (std::chrono::steady_clock::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

std::string CdpPage::screenshot_png() {
  return unbase64(send("Page.captureScreenshot", {{"format", "png"}})["data"].get<std::string>());
}

}  // namespace flowput::test
