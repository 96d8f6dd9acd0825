// soak_bench: `flowput serve` on the simulator for a long run (SOAK_S seconds, default 1800) under
// clients that come and go, and what it does to the server's memory, threads and event delivery.
//
// The server is its own process (`flowput serve --source sim:SCENARIO --listen 127.0.0.1:0`), so
// its resident memory and threads are read from /proc/PID. The scenario (written beside the
// results) drives the toy car back and forth across the table for the whole run and has a hand
// touch the table every 3 s at a different place each time. Meanwhile, over loopback gRPC:
//   - 20 churning clients: each connects (its own Client), subscribes to every kind of event
//     (objects, touches, layout; half of them with the initial state), keeps the stream 2–6 s,
//     cancels it, and reconnects after 0.1–0.5 s;
//   - one steady client subscribed for the whole run (callback API, like the churning ones);
//   - one slow client that reads an event every 200 ms with the blocking API: the server drops it
//     when its queue (events.max_queue) is full, and it reconnects;
//   - an application: registers the car at the start and two boxes during the warm-up; every
//     10 s registers the car again (refused: ALREADY_EXISTS) and a broken mesh (refused:
//     INVALID_ARGUMENT); every 2 s puts an element (anchored on the car when it is tracked, else on
//     the table), moves each live element once, and removes the oldest beyond six.
// Every event a client receives is checked against the bus's sequence (1, 2, 3, … over all
// events; a client subscribed to every kind sees each): a gap is a lost event, a step back a
// reordered one, counted for the streams that kept up (every churning and steady stream that
// ended by its own cancel; the slow client's are expected to be lost and are not counted).
// Latency per event: receive time minus the frame's arrival at the server (object and touch
// events), per window of SOAK_WINDOW_S (default 300 s).
//
// usage: soak_bench FLOWPUT OUT_DIR — prints a Markdown section on stdout, writes
// OUT_DIR/soak_rss.csv (t_s, rss_mb, threads every 5 s) and OUT_DIR/serve.log.
#include <signal.h>
#include <spawn.h>
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "io/mesh_io.hpp"
#include "server/client.hpp"
#include "sim/shapes.hpp"

extern char** environ;

using namespace flowput;
using namespace flowput::server;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

double env_seconds(const char* name, double fallback) {
  const char* v = std::getenv(name);
  if (!v || !*v) return fallback;
  char* end = nullptr;
  const double d = std::strtod(v, &end);
  if (end == v || !(d > 0)) {
    std::fprintf(stderr, "soak_bench: %s must be a positive number of seconds, got '%s'\n", name, v);
    std::exit(2);
  }
  return d;
}

std::string mesh_bytes(const TriangleMesh& m, const fs::path& dir, const std::string& name) {
  const fs::path p = dir / (name + ".ply");
  save_ply(p.string(), m);
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

// The car drives back and forth along y = 0.05 m (0.4 m legs at 0.1 m/s) for the whole run; the
// hand touches the table every 3 s, one second each, at places that cycle over a 5 × 3 grid in
// the table's south half (away from the car's lane).
std::string soak_scenario(double seconds) {
  std::ostringstream y;
  y << "name: soak\ndescription: the server soak (bench/server/soak_bench.cpp)\nframes: " << static_cast<int>(seconds * 30 + 300)
    << "\ntable: {size: [1.6, 1.0], base: wood}\nobjects:\n  - name: car\n    model: toy_car\n    path:\n      waypoints: [";
  const int legs = static_cast<int>(seconds / 4.0) + 4;
  for (int k = 0; k <= legs; ++k) y << (k ? ", " : "") << (k % 2 ? "[0.2, 0.05]" : "[-0.2, 0.05]");
  y << "]\n      speed: 0.1\n      start: 1.0\nhands:\n  - name: right\n    side: south\n    touches:\n";
  const int touches = static_cast<int>(seconds / 3.0) + 2;
  for (int k = 0; k < touches; ++k) {
    const double x = -0.4 + 0.2 * (k % 5), yy = -0.15 - 0.08 * ((k / 5) % 3);
    y << "      - {target: table, top: [" << x << ", " << yy << "], start: " << 2.0 + 3.0 * k << ", dwell: 1.0}\n";
  }
  return y.str();
}

struct Proc {
  long rss_kb = 0, threads = 0;
  double cpu_s = 0;  // user + system CPU of the whole process
};

Proc read_proc(pid_t pid) {
  Proc p;
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string key;
  while (in >> key) {
    if (key == "VmRSS:") in >> p.rss_kb;
    else if (key == "Threads:") in >> p.threads;
    std::string rest;
    std::getline(in, rest);
  }
  // /proc/PID/stat: fields 14 and 15 (utime, stime) in clock ticks, after the ')' closing the name.
  std::ifstream st("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  std::getline(st, line);
  if (const size_t close = line.rfind(')'); close != std::string::npos) {
    std::istringstream f(line.substr(close + 2));
    std::string skip;
    for (int i = 3; i < 14; ++i) f >> skip;
    long long utime = 0, stime = 0;
    f >> utime >> stime;
    p.cpu_s = static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
  }
  return p;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// What the clients saw, per window.
struct Window {
  std::vector<double> total_ms, delivery_ms;  // arrival → received, published → received
  std::uint64_t events = 0, lost = 0, reordered = 0, sessions = 0;
};

class Stats {
 public:
  Stats(Clock::time_point t0, double window_s, size_t windows) : t0_(t0), window_s_(window_s), windows_(windows) {}
  size_t window_of(Clock::time_point t) const {
    const double s = std::chrono::duration<double>(t - t0_).count();
    return std::min(windows_.size() - 1, static_cast<size_t>(std::max(0.0, s) / window_s_));
  }
  void add(const Event& e, std::int64_t now_ns, Clock::time_point now) {
    const double total = static_cast<double>(now_ns - e.frame_arrival_unix_ns) * 1e-6;
    const double delivery = static_cast<double>(now_ns - e.publish_unix_ns) * 1e-6;
    std::lock_guard lock(mutex_);
    Window& w = windows_[window_of(now)];
    ++w.events;
    if (e.sequence > 0 && e.kind != EventKind::element_layout) {
      w.total_ms.push_back(total);
      w.delivery_ms.push_back(delivery);
    }
  }
  void session(std::uint64_t lost, std::uint64_t reordered, Clock::time_point end) {
    std::lock_guard lock(mutex_);
    Window& w = windows_[window_of(end)];
    w.lost += lost;
    w.reordered += reordered;
    ++w.sessions;
  }
  std::vector<Window> windows() const {
    std::lock_guard lock(mutex_);
    return windows_;
  }

 private:
  const Clock::time_point t0_;
  const double window_s_;
  mutable std::mutex mutex_;
  std::vector<Window> windows_;
};

// Sequence check of one stream (its handler is never called concurrently).
struct SequenceCheck {
  std::uint64_t last = 0, lost = 0, reordered = 0;
  void see(std::uint64_t seq) {
    if (seq == 0) return;  // the initial state
    if (last != 0) {
      if (seq <= last) ++reordered;
      else lost += seq - last - 1;
    }
    last = std::max(last, seq);
  }
};

struct Counters {
  std::atomic<std::uint64_t> sessions{0}, session_errors{0}, connect_errors{0};
  std::atomic<std::uint64_t> slow_events{0}, slow_drops{0}, slow_sessions{0};
  std::atomic<std::uint64_t> puts{0}, moves{0}, removes{0}, element_errors{0};
  std::atomic<std::uint64_t> registered{0}, refused_expected{0}, register_errors{0};
  std::string last_error;
  std::mutex error_mutex;
  void error(const std::string& what) {
    std::lock_guard lock(error_mutex);
    last_error = what;
  }
};

// One churning (or, with `forever`, the steady) client.
void churn(const ClientOptions& opt, Stats& stats, Counters& c, const std::atomic<bool>& stop, unsigned seed, bool forever) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> keep(2.0, 6.0), pause(0.1, 0.5);
  while (!stop) {
    try {
      Client client(opt);
      SequenceCheck check;
      auto stream = client.subscribe_callback(
          [&](const Event& e) {
            stats.add(e, unix_now_ns(), Clock::now());
            check.see(e.sequence);
          },
          rng() % 2 == 0, true, true, true);
      const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(keep(rng)));
      while (!stop && (forever || Clock::now() < until)) {
        if (stream->wait(100ms)) break;  // ended by the server
      }
      const bool ended_by_server = stream->wait(0ms);
      stream->cancel();
      if (!stream->wait(5000ms)) c.error("a cancelled stream did not end within 5 s");
      const auto err = stream->error();
      ++c.sessions;
      if (ended_by_server && !stop) {
        ++c.session_errors;
        c.error(err ? err->what() : "a stream ended without an error");
      } else {
        stats.session(check.lost, check.reordered, Clock::now());
      }
    } catch (const std::exception& e) {
      ++c.connect_errors;
      c.error(e.what());
      std::this_thread::sleep_for(500ms);
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(pause(rng)));
  }
}

// Reads one event every 200 ms: the server drops it when its queue is full.
void slow_reader(const ClientOptions& opt, Counters& c, const std::atomic<bool>& stop) {
  while (!stop) {
    try {
      Client client(opt);
      auto stream = client.subscribe(false, true, true, true);
      ++c.slow_sessions;
      Event e;
      while (!stop && stream->next(e)) {
        ++c.slow_events;
        std::this_thread::sleep_for(200ms);
      }
      if (!stop) {
        const auto err = stream->error();
        if (err && err->code_name() == "RESOURCE_EXHAUSTED") ++c.slow_drops;
        else c.error(std::string("slow client: ") + (err ? err->what() : "stream ended"));
      }
      stream->cancel();
    } catch (const std::exception& e) {
      ++c.connect_errors;
      c.error(std::string("slow client: ") + e.what());
      std::this_thread::sleep_for(500ms);
    }
  }
}

std::shared_ptr<const render::RgbaImage> picture(int k) {
  auto img = std::make_shared<render::RgbaImage>(96, 64, render::Rgba8{static_cast<std::uint8_t>(40 * k), 160, 220, 255});
  for (int x = 0; x < 96; ++x) img->at(x, 0) = {255, 0, 0, 255};
  return img;
}

// The application: models, and elements put, moved and removed.
void application(const ClientOptions& opt, const fs::path& dir, double warmup_s, Counters& c, const std::atomic<bool>& stop) {
  Client client(opt);
  const std::string car = mesh_bytes(sim::make_shape("toy_car"), dir, "car");
  auto reg = [&](const std::string& name, const std::string& bytes) {
    try {
      client.register_model_bytes(name, bytes, "ply");
      ++c.registered;
    } catch (const ClientError& e) {
      ++c.register_errors;
      c.error(e.what());
    }
  };
  auto refused = [&](const std::string& name, const std::string& bytes, const char* want) {
    try {
      client.register_model_bytes(name, bytes, "ply");
      ++c.register_errors;
      c.error("model '" + name + "' was registered, expected " + want);
    } catch (const ClientError& e) {
      if (e.code_name() == want) ++c.refused_expected;
      else {
        ++c.register_errors;
        c.error(e.what());
      }
    }
  };
  reg("car", car);
  const auto t0 = Clock::now();
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> ux(-0.5f, 0.5f), uy(0.0f, 0.35f);
  std::vector<std::string> live;
  bool box_a = false, box_b = false;
  int k = 0;
  auto next_models = t0 + 10s;
  while (!stop) {
    const double t = std::chrono::duration<double>(Clock::now() - t0).count();
    if (!box_a && t > warmup_s * 0.3) reg("box_a", mesh_bytes(sim::make_shape("box_10x6x3"), dir, "box_a")), box_a = true;
    if (!box_b && t > warmup_s * 0.6) {
      TriangleMesh m = sim::make_shape("box_5x5x2");
      for (auto& v : m.vertices) v *= 1.5f;
      reg("box_b", mesh_bytes(m, dir, "box_b"));
      box_b = true;
    }
    if (Clock::now() >= next_models) {
      refused("car", car, "ALREADY_EXISTS");
      refused("broken", car.substr(0, car.size() / 3), "INVALID_ARGUMENT");
      next_models += 10s;
    }
    try {
      int car_id = 0;
      for (const ObjectInfo& o : client.status().objects)
        if (o.model_name == "car") car_id = o.object_id;
      ElementSpec e;
      e.id = "soak-" + std::to_string(k);
      e.content = picture(k % 6);
      e.size = {0.08f, 0.06f};
      e.anchor = car_id ? ElementAnchor{car_id, Eigen::Vector3f(0, 0, 0.03f)} : ElementAnchor{0, Eigen::Vector3f(ux(rng), uy(rng), 0)};
      e.draw_line = true;
      client.put_element(e);
      ++c.puts;
      ++k;
      for (const std::string& id : live) {
        client.move_element(id, ElementAnchor{0, Eigen::Vector3f(ux(rng), uy(rng), 0)});
        ++c.moves;
      }
      live.push_back(e.id);
      while (live.size() > 6) {
        client.remove_element(live.front());
        live.erase(live.begin());
        ++c.removes;
      }
    } catch (const ClientError& e) {
      // A car that is lost between the status and the put refuses its anchor: not an error.
      if (e.code_name() != "NOT_FOUND" && e.code_name() != "INVALID_ARGUMENT") {
        ++c.element_errors;
        c.error(e.what());
      }
    }
    for (int i = 0; i < 20 && !stop; ++i) std::this_thread::sleep_for(100ms);
  }
}

pid_t spawn_server(const std::string& flowput, const fs::path& dir) {
  const std::string scenario = (dir / "soak.yaml").string(), port_file = (dir / "port").string(), log = (dir / "serve.log").string();
  std::vector<std::string> args = {flowput, "serve", "--source", "sim:" + scenario, "--listen", "127.0.0.1:0", "--port-file", port_file, "--quiet"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  pid_t pid = 0;
  if (posix_spawn(&pid, flowput.c_str(), &fa, nullptr, argv.data(), environ) != 0) {
    std::fprintf(stderr, "soak_bench: cannot start %s\n", flowput.c_str());
    std::exit(1);
  }
  posix_spawn_file_actions_destroy(&fa);
  return pid;
}

std::string fmt(double v, int digits = 1) {
  if (std::isnan(v)) return "–";
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: soak_bench FLOWPUT OUT_DIR (SOAK_S seconds, default 1800; SOAK_WINDOW_S, default 300)\n");
    return 2;
  }
  const std::string flowput = argv[1];
  const fs::path dir = argv[2];
  fs::create_directories(dir);
  const double seconds = env_seconds("SOAK_S", 1800);
  const double window_s = std::min(env_seconds("SOAK_WINDOW_S", 300), seconds);
  const double warmup_s = std::min(120.0, 0.2 * seconds);
  constexpr int kChurning = 20;
  std::ofstream(dir / "soak.yaml") << soak_scenario(seconds + 60);

  const pid_t pid = spawn_server(flowput, dir);
  int port = 0;
  for (int i = 0; i < 600 && port == 0; ++i) {
    std::this_thread::sleep_for(100ms);
    std::ifstream in(dir / "port");
    in >> port;
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) {
      std::fprintf(stderr, "soak_bench: flowput serve exited at start; see %s\n", (dir / "serve.log").c_str());
      return 1;
    }
  }
  if (port == 0) {
    std::fprintf(stderr, "soak_bench: flowput serve did not report its port within 60 s\n");
    kill(pid, SIGKILL);
    return 1;
  }
  const ClientOptions opt{"127.0.0.1:" + std::to_string(port), "", 30};
  const Proc at_start = read_proc(pid);

  const auto t0 = Clock::now();
  Stats stats(t0, window_s, static_cast<size_t>(std::ceil(seconds / window_s)));
  Counters counters;
  std::atomic<bool> stop{false};
  std::vector<std::thread> threads;
  threads.emplace_back(application, opt, dir, warmup_s, std::ref(counters), std::cref(stop));
  std::this_thread::sleep_for(1s);
  for (int i = 0; i < kChurning; ++i) threads.emplace_back(churn, opt, std::ref(stats), std::ref(counters), std::cref(stop), 100u + i, false);
  threads.emplace_back(churn, opt, std::ref(stats), std::ref(counters), std::cref(stop), 99u, true);
  threads.emplace_back(slow_reader, opt, std::ref(counters), std::cref(stop));

  // Every 5 s: the server's RSS, threads and CPU, and its GetStatus (stage times, rates, sizes).
  std::ofstream csv(dir / "soak_rss.csv");
  csv << "t_s,rss_mb,threads\n";
  std::ofstream status_csv(dir / "soak_status.csv");
  status_csv << "t_s,rss_mb,threads,cpu_s,source_frames,frames_processed,frames_skipped,frame_rate_hz,preprocess_ms,tracking_ms,"
                "recognition_ms,perception_ms,touch_ms,events_ms,objects,subscribers,events_published,background_updates,"
                "background_median_ms,elements\n";
  Client status_client(opt);
  std::vector<std::pair<double, Proc>> samples;
  std::vector<std::pair<double, RuntimeStatus>> statuses;
  Proc after_warmup{};
  bool server_died = false;
  while (true) {
    const double t = std::chrono::duration<double>(Clock::now() - t0).count();
    if (t >= seconds) break;
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) {
      server_died = true;
      break;
    }
    const Proc p = read_proc(pid);
    samples.emplace_back(t, p);
    if (t >= warmup_s && after_warmup.rss_kb == 0) after_warmup = p;
    csv << fmt(t, 0) << "," << fmt(static_cast<double>(p.rss_kb) / 1024.0, 2) << "," << p.threads << "\n" << std::flush;
    try {
      const RuntimeStatus s = status_client.status();
      statuses.emplace_back(t, s);
      status_csv << fmt(t, 0) << "," << fmt(static_cast<double>(p.rss_kb) / 1024.0, 2) << "," << p.threads << "," << fmt(p.cpu_s, 2) << ","
                 << s.source.status.frames << "," << s.frames_processed << "," << s.frames_skipped << "," << fmt(s.frame_rate_hz, 1) << ","
                 << fmt(s.median.preprocess_ms, 2) << "," << fmt(s.median.tracking_ms, 2) << "," << fmt(s.median.recognition_ms, 2) << ","
                 << fmt(s.median.total_ms, 2) << "," << fmt(s.median.touch_ms, 2) << "," << fmt(s.median.events_ms, 3) << ","
                 << s.objects.size() << "," << s.subscribers << "," << s.events_published << "," << s.background.updates << ","
                 << fmt(s.background.median_total_ms, 2) << "," << s.background.elements << "\n"
                 << std::flush;
    } catch (const std::exception& e) {
      counters.error(std::string("status: ") + e.what());
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(std::min(5.0, seconds - t)));
  }
  const Proc at_end_connected = server_died ? Proc{} : read_proc(pid);
  stop = true;
  for (auto& t : threads) t.join();
  std::this_thread::sleep_for(3s);  // the server notices the last streams end
  const Proc at_end = server_died ? Proc{} : read_proc(pid);
  RuntimeStatus final_status;
  bool status_ok = false;
  if (!server_died) {
    try {
      final_status = Client(opt).status();
      status_ok = true;
    } catch (const std::exception& e) {
      counters.error(std::string("final status: ") + e.what());
    }
    kill(pid, SIGTERM);
  }
  int status = 0;
  bool clean_exit = false;
  for (int i = 0; i < 100 && !server_died; ++i) {
    if (waitpid(pid, &status, WNOHANG) == pid) {
      clean_exit = WIFEXITED(status) && WEXITSTATUS(status) == 0;
      break;
    }
    std::this_thread::sleep_for(100ms);
    if (i == 99) kill(pid, SIGKILL), waitpid(pid, &status, 0);
  }

  // The report.
  const auto mb = [](long kb) { return static_cast<double>(kb) / 1024.0; };
  const std::vector<Window> windows = stats.windows();
  std::uint64_t lost = 0, reordered = 0, events = 0;
  for (const Window& w : windows) lost += w.lost, reordered += w.reordered, events += w.events;
  long peak_after = 0;
  for (const auto& [t, p] : samples)
    if (t >= warmup_s) peak_after = std::max(peak_after, p.rss_kb);
  const long last_rss = samples.empty() ? 0 : samples.back().second.rss_kb;

  std::printf("## Server soak\n\n");
  std::printf("`flowput serve --source sim:` (bench/server/soak_bench.cpp, scripts/bench.d/92-soak.sh) for %s min: the toy car driving "
              "back and forth, a hand touching the table every 3 s; %d clients connecting, subscribing (objects, touches, layout), "
              "cancelling after 2–6 s and reconnecting, one steady client for the whole run, one client reading an event every "
              "200 ms; an application registering models (the car, two boxes in the warm-up; every 10 s the car again and a broken "
              "mesh, both refused), putting an element every 2 s, moving the live ones and removing all but six. The warm-up is "
              "the first %s s.\n\n",
              fmt(seconds / 60.0, 1).c_str(), kChurning, fmt(warmup_s, 0).c_str());
  if (server_died) std::printf("**The server died during the run** (see serve.log).\n\n");
  std::printf("| window | server RSS at its end (MB) | events received | lost | reordered | streams | p50 latency (ms) | p99 latency (ms) | "
              "p50 delivery (ms) | p99 delivery (ms) | frames/s processed | perception median (ms) | server CPU (cores) |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (size_t i = 0; i < windows.size(); ++i) {
    const Window& w = windows[i];
    const double begin = static_cast<double>(i) * window_s, end = std::min(seconds, static_cast<double>(i + 1) * window_s);
    long rss = 0;
    for (const auto& [t, p] : samples)
      if (t <= end) rss = p.rss_kb;
    // From the GetStatus samples inside the window: its frame rate, the median of the pipeline's
    // per-frame medians, and the server's CPU over the window's RSS samples.
    const std::pair<double, RuntimeStatus>*first = nullptr, *last = nullptr;
    std::vector<double> perception_ms;
    for (const auto& ts : statuses)
      if (ts.first >= begin && ts.first <= end) {
        if (!first) first = &ts;
        last = &ts;
        perception_ms.push_back(ts.second.median.total_ms);
      }
    double fps = std::nan(""), cores = std::nan("");
    if (first && last && last->first > first->first)
      fps = static_cast<double>(last->second.frames_processed - first->second.frames_processed) / (last->first - first->first);
    const std::pair<double, Proc>*p0 = nullptr, *p1 = nullptr;
    for (const auto& tp : samples)
      if (tp.first >= begin && tp.first <= end) {
        if (!p0) p0 = &tp;
        p1 = &tp;
      }
    if (p0 && p1 && p1->first > p0->first) cores = (p1->second.cpu_s - p0->second.cpu_s) / (p1->first - p0->first);
    std::printf("| %s–%s min | %s | %llu | %llu | %llu | %llu | %s | %s | %s | %s | %s | %s | %s |\n", fmt(begin / 60, 1).c_str(),
                fmt(end / 60, 1).c_str(), fmt(mb(rss)).c_str(), static_cast<unsigned long long>(w.events),
                static_cast<unsigned long long>(w.lost), static_cast<unsigned long long>(w.reordered),
                static_cast<unsigned long long>(w.sessions), fmt(quantile(w.total_ms, 0.5)).c_str(), fmt(quantile(w.total_ms, 0.99)).c_str(),
                fmt(quantile(w.delivery_ms, 0.5), 2).c_str(), fmt(quantile(w.delivery_ms, 0.99), 2).c_str(), fmt(fps).c_str(),
                fmt(quantile(perception_ms, 0.5)).c_str(), fmt(cores, 2).c_str());
  }
  std::printf("\nLatency: from the frame's arrival at the server to the client's handler (object and touch events; the pipeline "
              "included); delivery: from the bus's publish to the handler. Lost and reordered: gaps and steps back in the bus's "
              "sequence, over the streams that kept up (ended by their own cancel).\n\n");
  std::printf("- Server RSS: %s MB at start, %s MB after the warm-up, %s MB at the end, peak after the warm-up %s MB: "
              "**%s MB growth after the warm-up** (target ≤ 5 MB). Every 5 s in soak_rss.csv.\n",
              fmt(mb(at_start.rss_kb)).c_str(), fmt(mb(after_warmup.rss_kb)).c_str(), fmt(mb(last_rss)).c_str(),
              fmt(mb(peak_after)).c_str(), fmt(mb(last_rss - after_warmup.rss_kb)).c_str());
  std::printf("- Events: %llu received by the churning and steady clients, **%llu lost, %llu reordered** (target 0) over %llu streams; "
              "%llu streams ended by the server while keeping up, %llu connections failed.\n",
              static_cast<unsigned long long>(events), static_cast<unsigned long long>(lost), static_cast<unsigned long long>(reordered),
              static_cast<unsigned long long>(counters.sessions.load()), static_cast<unsigned long long>(counters.session_errors.load()),
              static_cast<unsigned long long>(counters.connect_errors.load()));
  std::printf("- Slow client: %llu events read over %llu streams, dropped by the server %llu times (RESOURCE_EXHAUSTED, its queue full).\n",
              static_cast<unsigned long long>(counters.slow_events.load()), static_cast<unsigned long long>(counters.slow_sessions.load()),
              static_cast<unsigned long long>(counters.slow_drops.load()));
  std::printf("- Application: %llu models registered, %llu registrations refused as expected, %llu unexpected answers; %llu elements "
              "put, %llu moves, %llu removed, %llu unexpected errors.\n",
              static_cast<unsigned long long>(counters.registered.load()), static_cast<unsigned long long>(counters.refused_expected.load()),
              static_cast<unsigned long long>(counters.register_errors.load()), static_cast<unsigned long long>(counters.puts.load()),
              static_cast<unsigned long long>(counters.moves.load()), static_cast<unsigned long long>(counters.removes.load()),
              static_cast<unsigned long long>(counters.element_errors.load()));
  std::printf("- Server threads: %ld at start, %ld after the warm-up, %ld at the end with every client connected, **%ld after they "
              "left**.\n",
              at_start.threads, after_warmup.threads, at_end_connected.threads, at_end.threads);
  if (status_ok)
    std::printf("- At the end the server reported %lld frames processed, %llu events published, %zu subscribers, %llu subscribers "
                "dropped, %zu models; it %s on SIGTERM.\n",
                static_cast<long long>(final_status.frames_processed), static_cast<unsigned long long>(final_status.events_published),
                final_status.subscribers, static_cast<unsigned long long>(final_status.subscribers_dropped), final_status.models,
                clean_exit ? "exited cleanly (status 0)" : "did not exit cleanly");
  if (!counters.last_error.empty()) std::printf("- Last unexpected error: %s\n", counters.last_error.c_str());
  std::printf("\n");
  return server_died ? 1 : 0;
}
