// web_bench: the web endpoint in a real browser (flowput serve --http, in this process).
//
//  1. Event → browser callback: the simulated toy car drives a loop in real time (an object event
//     nearly every frame) and a simulated hand touches the table every 2 s; ten pages of
//     web/bench/latency.html in one headless Chromium subscribe over the socket (flowput.js) and
//     note, per event, the page's clock at the callback minus the event's publish_unix_ns (and
//     minus ready_unix_ns: the pipeline's end). One machine, one system clock. Median and 90th
//     percentile over every event at every page, against the target of ≤ 5 ms median.
//  2. The inspector's redraw rate: web/inspector.html alone against the same scene (depth and
//     colour frames at 10 Hz, the events), draws per second over 5 s, against ≥ 30; and how soon
//     after its navigation started it drew the tracked car, against ≤ 2 s.
// Prints a Markdown section on stdout (scripts/bench.d/93-web.sh). Without chromium it says so.
#include <algorithm>
#include <atomic>
#include <mutex>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include "cdp.hpp"
#include "io/mesh_io.hpp"
#include "sensor/sim_source.hpp"
#include "server/grpc_server.hpp"
#include "server/runtime.hpp"
#include "sim/scenario.hpp"
#include "sim/shapes.hpp"
#include "web/web_server.hpp"

using namespace flowput;
using nlohmann::json;

namespace {

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::ptrdiff_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[static_cast<size_t>(k)];
}

sim::Scenario scene() {
  std::string touches;
  for (int k = 0; k < 30; ++k) {
    char line[128];
    std::snprintf(line, sizeof line, "      - {target: table, top: [%.1f, %.2f], start: %.1f, dwell: 1.0}\n", 0.1 * (k % 3 - 1), k % 2 ? -0.3 : -0.25, 1.5 + 2.0 * k);
    touches += line;
  }
  const std::string yaml =
      "name: web_bench\nframes: 100000\ntable: {size: [1.6, 1.0], base: wood}\nobjects:\n"
      "  - {name: car, model: toy_car, path: {waypoints: [[-0.3, 0.0], [0.3, 0.0], [0.3, 0.2], [-0.3, 0.2], [-0.3, 0.0], [0.3, 0.0], [0.3, 0.2], [-0.3, 0.2], [-0.3, 0.0]], speed: 0.1, start: 0.5}}\n"
      "hands:\n  - name: right\n    side: south\n    touches:\n" + touches;
  return sim::parse_scenario(yaml, "web_bench.yaml", ".");
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 20;
  int pages = 10;
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::string(argv[i]) == "--seconds") seconds = std::atof(argv[i + 1]);
    if (std::string(argv[i]) == "--pages") pages = std::atoi(argv[i + 1]);
  }
  std::printf("## Web: the socket in a browser\n\n");
  double load_start[1] = {-1};
  getloadavg(load_start, 1);
  const auto chromium = test::find_chromium();
  if (!chromium) {
    std::printf("Not measured: chromium is not installed (apt-get install chromium).\n");
    return 0;
  }
  server::ServerConfig cfg;
  server::Runtime rt(std::make_unique<sensor::SimSource>(scene()), cfg);
  rt.start();
  server::GrpcServerConfig g;
  g.listen = "127.0.0.1:0";
  server::GrpcServer grpc(rt, g);
  web::WebServerConfig w;
  w.listen = "127.0.0.1:0";
  w.root = FLOWPUT_WEB_BUILD_DIR;
  web::WebServer web(rt, grpc, w);
  const auto ply = std::filesystem::temp_directory_path() / "flowput_web_bench_car.ply";
  save_ply(ply.string(), sim::make_shape("toy_car"));
  server::ModelRequest m;
  m.name = "car";
  m.mesh_path = ply.string();
  rt.register_model(m);
  const std::string base = "http://127.0.0.1:" + std::to_string(web.port());

  // The same socket read by C++ clients in this process (ws_client.hpp): the server's and the
  // kernel's share of the time, without a browser.
  std::vector<double> native;
  {
    std::mutex mutex;
    std::vector<std::thread> readers;
    std::atomic<bool> stop{false};
    for (int i = 0; i < pages; ++i)
      readers.emplace_back([&] {
        test::WsClient ws("127.0.0.1", web.port(), "/ws");
        ws.read(5);  // hello
        ws.send(R"({"id": 1, "subscribe": {"objects": true, "touches": true}})");
        std::vector<double> mine;
        while (!stop) {
          const auto got = ws.read(0.5);
          if (!got || got->binary) continue;
          const std::int64_t now = server::unix_now_ns();
          const json j = json::parse(got->data);
          if (!j.contains("events")) continue;
          for (const json& e : j["events"]) mine.push_back(static_cast<double>(now - std::stoll(e["publish_unix_ns"].get<std::string>())) / 1e6);
        }
        std::lock_guard lock(mutex);
        native.insert(native.end(), mine.begin(), mine.end());
      });
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds / 2));
    stop = true;
    for (auto& t : readers) t.join();
  }

  test::Chromium browser(*chromium);
  std::vector<std::unique_ptr<test::CdpPage>> open;
  std::vector<double> publish, ready, date, publish_one;
  json kinds = json::object();
  // `n` pages subscribed for `s` seconds: every page's latencies. One page first (where the time
  // goes without ten renderers waking for each event), then all of them.
  auto measure = [&](int n, double s, bool keep) -> bool {
    while (static_cast<int>(open.size()) < n) open.push_back(browser.new_page(800, 600));
    for (int i = 0; i < n; ++i) open[static_cast<size_t>(i)]->navigate(base + "/bench/latency.html");
    for (int i = 0; i < n; ++i)
      if (!open[static_cast<size_t>(i)]->wait_for("window.bench && bench.ready", 30)) return false;
    std::this_thread::sleep_for(std::chrono::duration<double>(s));
    for (int i = 0; i < n; ++i) {
      const json b = open[static_cast<size_t>(i)]->eval("({publish: bench.publish_ms, ready: bench.ready_ms, date: bench.date_ms, kinds: bench.kinds})");
      if (!keep) {
        for (const auto& v : b["publish"]) publish_one.push_back(v.get<double>());
        continue;
      }
      for (const auto& v : b["date"]) date.push_back(v.get<double>());
      for (const auto& v : b["publish"]) publish.push_back(v.get<double>());
      for (const auto& v : b["ready"]) ready.push_back(v.get<double>());
      for (const auto& [k, v] : b["kinds"].items()) kinds[k] = kinds.value(k, 0) + v.get<int>();
    }
    for (int i = 0; i < n; ++i) open[static_cast<size_t>(i)]->navigate("about:blank");
    return true;
  };
  if (!measure(1, seconds / 2, false) || !measure(pages, seconds, true)) {
    std::printf("Not measured: a bench page did not subscribe.\n");
    return 1;
  }
  const server::RuntimeStatus st = rt.status();

  // The inspector alone.
  auto& page = open.front();
  page->navigate(base + "/inspector.html");
  page->bring_to_front();
  page->wait_for("window.inspector && inspector.depthHeader && inspector.draws > 30", 30);
  page->wait_for("inspector.firstObjectMs != null", 10);
  const json first = page->eval("inspector.firstObjectMs");
  const double first_ms = first.is_number() ? first.get<double>() : -1;
  const json a = page->eval("[inspector.draws, performance.now(), inspector.events]");
  std::this_thread::sleep_for(std::chrono::seconds(5));
  const json b = page->eval("[inspector.draws, performance.now(), inspector.events]");
  const double fps = (b[0].get<double>() - a[0].get<double>()) * 1000.0 / (b[1].get<double>() - a[1].get<double>());
  const double events_s = (b[2].get<double>() - a[2].get<double>()) * 1000.0 / (b[1].get<double>() - a[1].get<double>());
  web.shutdown();
  grpc.shutdown();
  rt.stop();

  const double med = percentile(publish, 0.5);
  std::printf("`bench/web/web_bench` (`scripts/bench.d/93-web.sh`): the server in the bench's process with `--http` on loopback, the "
              "simulated toy car driving a loop in real time and a hand touching the table every 2 s; %d pages of "
              "`web/bench/latency.html` open in one headless Chromium (Debian's), each subscribed over the socket with `flowput.js`, "
              "for %.0f s. Per event at every page: the page's clock at the callback minus the event's `publish_unix_ns` (and minus "
              "`ready_unix_ns`, the pipeline's end); one machine, one system clock (the page's `performance.timeOrigin + "
              "performance.now()`, 0.1 ms steps). The pipeline ran at %.1f frames/s, %.2f ms median.\n\n",
              pages, seconds, st.frame_rate_hz, st.median.total_ms);
  std::printf("| quantity | median | 90th percentile | events | target | met |\n|---|---|---|---|---|---|\n");
  std::printf("| published → browser callback, %d pages | %.2f ms | %.2f ms | %zu (%s) | ≤ 5 ms median | %s |\n", pages, med, percentile(publish, 0.9),
              publish.size(), kinds.dump().c_str(), med <= 5 ? "yes" : "no");
  std::printf("| published → browser callback, 1 page, %.0f s before | %.2f ms | %.2f ms | %zu | — | — |\n", seconds / 2, percentile(publish_one, 0.5),
              percentile(publish_one, 0.9), publish_one.size());
  std::printf("| published → C++ socket client in the server's process, %d sockets, %.0f s before | %.2f ms | %.2f ms | %zu | — | — |\n", pages, seconds / 2,
              percentile(native, 0.5), percentile(native, 0.9), native.size());
  std::printf("| pipeline done → browser callback | %.2f ms | %.2f ms | %zu | — | — |\n", percentile(ready, 0.5), percentile(ready, 0.9), ready.size());
  std::printf("| published → browser callback by `Date.now()` (whole ms) | %.1f ms | %.1f ms | %zu | — | — |\n", percentile(date, 0.5), percentile(date, 0.9), date.size());
  std::printf("| inspector redraws (depth, colour, IR and table canvases), alone | %.1f /s | — | %.0f events/s drawn | ≥ 30 /s | %s |\n", fps, events_s,
              fps >= 30 ? "yes" : "no");
  std::printf("| inspector: navigation start → the tracked car drawn | %.0f ms | — | — | ≤ 2000 ms | %s |\n\n", first_ms,
              first_ms >= 0 && first_ms <= 2000 ? "yes" : "no");
  double load_end[1] = {-1};
  getloadavg(load_end, 1);
  std::printf("Headless Chromium paces `requestAnimationFrame` at 60 Hz; the inspector draws on every animation frame. The machine's "
              "1-minute load average: %.1f when the bench started, %.1f when it ended (%u hardware threads).\n",
              load_start[0], load_end[0], std::thread::hardware_concurrency());
  return 0;
}
