// server_bench: the running system's delivery over loopback gRPC with twenty clients subscribed.
//
//  1. Latency: the simulated toy car drives along a path in real time (a move event nearly every
//     frame); each of 20 clients notes when each event arrives. Reported: the median time from
//     the frame's arrival to the event at a client, the pipeline's own median time, and the part
//     above the pipeline, against the target of ≤ 1 ms: per event received, the receive time
//     minus the moment the pipeline (perception, then touch detection) was done with its frame
//     (Event.ready_unix_ns, stamped on the frame thread; one clock, one machine), its median over
//     all events and clients. Split into ready → published (the events step) and published →
//     received. A
//     simulated hand touches the table beside the car's loop six times meanwhile: the same for
//     its touch events (the pipeline then is perception + touch detection).
//     Delivery (grpc_server.cpp): the publishing thread starts each idle stream's write, each
//     stream's OnWriteDone its next. Measured twice, 13 s each, with the two ways the C++ client
//     reads (both 20 clients in this process, each with its own Client, their channels sharing
//     one loopback TCP connection: gRPC's subchannel pool):
//       a. callback readers (Client::subscribe_callback, a ClientReadReactor): each event is
//          handed to the client's function on the gRPC thread that read it (the number);
//       b. blocking readers: 20 threads, each in its own EventStream::next().
//  2. Throughput: events published straight onto the bus as fast as twenty clients (the blocking
//     readers) take them without any being dropped (queues large enough); events/s to each client.
// Prints a Markdown section on stdout (scripts/bench.d/90-server.sh).
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include "io/mesh_io.hpp"
#include "sensor/sim_source.hpp"
#include "server/client.hpp"
#include "server/grpc_server.hpp"
#include "server/runtime.hpp"
#include "sim/shapes.hpp"

using namespace flowput;
using namespace flowput::server;
using namespace std::chrono_literals;

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

std::string car_ply() {
  const auto p = std::filesystem::temp_directory_path() / "flowput_server_bench_car.ply";
  save_ply(p.string(), sim::make_shape("toy_car"));
  std::ifstream in(p, std::ios::binary);
  std::string b((std::istreambuf_iterator<char>(in)), {});
  std::filesystem::remove(p);
  return b;
}

constexpr int kClients = 20;
constexpr int kSeconds = 13;  // each latency phase

// One client's receive times of one phase (ms).
struct Samples {
  std::vector<double> total, delivery, above, step, touch_total, touch_delivery, touch_above, touch_step;
  void add(const Event& e, std::int64_t now) {
    const auto ms = [](std::int64_t d) { return static_cast<double>(d) * 1e-6; };
    if (e.sequence > 0 && e.kind == EventKind::object_moved) {
      total.push_back(ms(now - e.frame_arrival_unix_ns));
      delivery.push_back(ms(now - e.publish_unix_ns));
      above.push_back(ms(now - e.ready_unix_ns));
      step.push_back(ms(e.publish_unix_ns - e.ready_unix_ns));
    }
    if (e.kind == EventKind::touch) {
      touch_total.push_back(ms(now - e.frame_arrival_unix_ns));
      touch_delivery.push_back(ms(now - e.publish_unix_ns));
      touch_above.push_back(ms(now - e.ready_unix_ns));
      touch_step.push_back(ms(e.publish_unix_ns - e.ready_unix_ns));
    }
  }
  void append(const Samples& o) {
    const auto cat = [](std::vector<double>& a, const std::vector<double>& b) { a.insert(a.end(), b.begin(), b.end()); };
    cat(total, o.total), cat(delivery, o.delivery), cat(above, o.above), cat(step, o.step);
    cat(touch_total, o.touch_total), cat(touch_delivery, o.touch_delivery), cat(touch_above, o.touch_above), cat(touch_step, o.touch_step);
  }
};

// touch_ms of the frames with the hand at the table while `measuring` (the simulator's contact
// ground truth has an entry while the fingertip is near its target): the status' median covers
// handless frames too.
std::thread touch_poller(Runtime& rt, std::atomic<bool>& measuring, std::vector<double>& out) {
  return std::thread([&rt, &measuring, &out] {
    std::int64_t last_frame = -1;
    while (measuring) {
      const RuntimeStatus ps = rt.status();
      if (ps.frames_processed != last_frame && !rt.sim_source()->last_frame_truth().contacts.empty()) out.push_back(ps.last.touch_ms);
      last_frame = ps.frames_processed;
      std::this_thread::sleep_for(5ms);
    }
  });
}

}  // namespace

int main(int argc, char** argv) {
  int background_nice = LayoutWorkerConfig{}.nice;  // --background-nice N: to compare against 0
  int sim_nice = ServerConfig{}.sim_capture_nice;    // --sim-nice N: likewise
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::string(argv[i]) == "--background-nice") background_nice = std::atoi(argv[i + 1]);
    if (std::string(argv[i]) == "--sim-nice") sim_nice = std::atoi(argv[i + 1]);
  }
  // The car drives its 1.6 m loop twice (32 s) and the hand touches the table beside it every
  // 2 s: through both latency phases.
  std::string touches;
  for (int k = 0; k < 15; ++k) {
    char line[128];
    std::snprintf(line, sizeof line, "      - {target: table, top: [%.1f, %.2f], start: %.1f, dwell: 1.0}\n", 0.1 * (k % 3 - 1), k % 2 ? -0.3 : -0.25, 1.5 + 2.0 * k);
    touches += line;
  }
  const std::string yaml =
      "name: server_bench\nframes: 100000\ntable: {size: [1.6, 1.0], base: wood}\nobjects:\n"
      "  - {name: car, model: toy_car, path: {waypoints: [[-0.3, 0.0], [0.3, 0.0], [0.3, 0.2], [-0.3, 0.2], [-0.3, 0.0], [0.3, 0.0], [0.3, 0.2], [-0.3, 0.2], [-0.3, 0.0]], speed: 0.1, start: 0.5}}\n"
      "hands:\n  - name: right\n    side: south\n    touches:\n" + touches;
  auto src = std::make_unique<sensor::SimSource>(sim::parse_scenario(yaml, "server_bench.yaml", "."));
  ServerConfig cfg;
  cfg.events.max_queue = 1 << 20;
  cfg.background.nice = background_nice;
  cfg.sim_capture_nice = sim_nice;
  Runtime rt(std::move(src), cfg);
  rt.start();
  GrpcServerConfig g;
  g.listen = "127.0.0.1:0";
  GrpcServer grpc(rt, g);
  const ClientOptions copt{grpc.address(), "", 30};
  Client(copt).register_model_bytes("car", car_ply(), "ply");

  // 1a. Latency with the pipeline running, callback readers.
  Samples cb;
  std::vector<double> touch_frames_ms;
  {
    std::vector<Samples> per(kClients);
    std::atomic<bool> measuring{true};
    std::vector<std::unique_ptr<Client>> clients;
    std::vector<std::unique_ptr<EventCallbackStream>> streams;
    for (int c = 0; c < kClients; ++c) {
      clients.push_back(std::make_unique<Client>(copt));
      streams.push_back(clients.back()->subscribe_callback(
          [&, c](const Event& e) {
            const std::int64_t now = unix_now_ns();
            if (measuring) per[c].add(e, now);
          },
          false, true, true));
    }
    while (rt.bus().subscribers() < kClients) std::this_thread::sleep_for(10ms);
    std::thread poller = touch_poller(rt, measuring, touch_frames_ms);
    std::this_thread::sleep_for(std::chrono::seconds(kSeconds));
    measuring = false;
    poller.join();
    streams.clear();  // cancels them and waits until gRPC is done with each
    for (const Samples& s : per) cb.append(s);
    while (rt.bus().subscribers() > 0) std::this_thread::sleep_for(10ms);
  }
  const RuntimeStatus st_cb = rt.status();

  // 1b. The same with blocking readers: a thread per client in EventStream::next().
  Samples bl;
  std::vector<Samples> per(kClients);
  std::vector<std::atomic<std::uint64_t>> received(kClients);
  std::atomic<bool> measuring{true};
  std::vector<std::thread> readers;
  for (int c = 0; c < kClients; ++c)
    readers.emplace_back([&, c] {
      Client client(copt);
      auto stream = client.subscribe(false, true, true);
      Event e;
      while (stream->next(e)) {
        const std::int64_t now = unix_now_ns();
        if (measuring) per[c].add(e, now);
        received[c] = e.sequence;
      }
    });
  while (rt.bus().subscribers() < kClients) std::this_thread::sleep_for(10ms);
  std::this_thread::sleep_for(std::chrono::seconds(kSeconds));
  measuring = false;
  std::this_thread::sleep_for(200ms);  // readers finish the event they hold
  for (const Samples& s : per) bl.append(s);
  const RuntimeStatus st_bl = rt.status();
  const double touch_ms = median(touch_frames_ms);

  // 2. Throughput: stop the source's events (no more frames matter), publish as fast as the
  // clients drain, with at most 2000 events in flight per client so nothing is dropped.
  std::vector<Event> batch(100);
  for (auto& e : batch) {
    e.kind = EventKind::object_moved;
    e.object.model_name = "car";
  }
  const std::uint64_t n = 30000;
  const auto t0 = std::chrono::steady_clock::now();
  std::uint64_t sent = 0;
  while (sent < n) {
    std::uint64_t slowest = UINT64_MAX;
    for (auto& r : received) slowest = std::min<std::uint64_t>(slowest, r);
    if (rt.bus().published() - slowest > 2000) {
      std::this_thread::yield();
      continue;
    }
    rt.bus().publish(batch);
    sent += batch.size();
  }
  const std::uint64_t target = rt.bus().published();
  for (auto& r : received)
    while (r < target) std::this_thread::sleep_for(1ms);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double per_client = static_cast<double>(sent) / secs;
  const std::uint64_t dropped = rt.bus().dropped();

  grpc.shutdown();
  rt.stop();
  for (auto& t : readers) t.join();

  const auto yes = [](double v) { return v <= 1.0 ? "yes" : "no"; };
  std::printf("## Server: event delivery over gRPC (loopback, %d clients)\n\n", kClients);
  std::printf("`server_bench`: `sim:` toy car driving a 1.6 m loop (twice) at 10 cm/s in real time, %d clients subscribed on loopback, "
              "a simulated hand touching the table beside it every 2 s; %d s with the clients reading by callback (%zu move and %zu touch "
              "events received), then %d s with them reading by blocking calls (%zu and %zu). The machine was shared with other builds: "
              "times are noisy.\n\n",
              kClients, kSeconds, cb.total.size(), cb.touch_total.size(), kSeconds, bl.total.size(), bl.touch_total.size());
  std::printf("| quantity | paper | ours (median) | target | met |\n|---|---|---|---|---|\n");
  std::printf("| frame arrival → event at a client (callback readers; blocking readers) | — | %.2f ms; %.2f ms | — | — |\n", median(cb.total),
              median(bl.total));
  std::printf("| the pipeline's own time (perception) | 19.9 ms (§8.1) | %.2f ms | — | — |\n", st_cb.median.total_ms);
  std::printf("| **above the pipeline, object moves, callback readers**: pipeline done → event at a client (of it: events step %.3f ms, publish → client %.3f ms) | — | %.3f ms | ≤ 1 ms | %s |\n",
              median(cb.step), median(cb.delivery), median(cb.above), yes(median(cb.above)));
  std::printf("| above the pipeline, object moves, blocking readers (events step %.3f ms, publish → client %.3f ms) | — | %.3f ms | ≤ 1 ms | %s |\n",
              median(bl.step), median(bl.delivery), median(bl.above), yes(median(bl.above)));
  std::printf("| frame arrival → touch event at a client (callback; blocking) | — | %.2f ms; %.2f ms | — | — |\n", median(cb.touch_total),
              median(bl.touch_total));
  std::printf("| touch detection + tracking + regions (`touch_ms`, after perception; %zu frames with the hand at the table) | 0.3 ms (§8.1) | %.2f ms | ≤ 0.3 ms (issue 4) | %s |\n",
              touch_frames_ms.size(), touch_ms, touch_ms <= 0.3 ? "yes" : "no");
  std::printf("| **touch events above the pipeline, callback readers** (events step %.3f ms, publish → client %.3f ms) | — | %.3f ms | ≤ 1 ms | %s |\n",
              median(cb.touch_step), median(cb.touch_delivery), median(cb.touch_above), yes(median(cb.touch_above)));
  std::printf("| touch events above the pipeline, blocking readers (events step %.3f ms, publish → client %.3f ms) | — | %.3f ms | ≤ 1 ms | %s |\n",
              median(bl.touch_step), median(bl.touch_delivery), median(bl.touch_above), yes(median(bl.touch_above)));
  std::printf("| the frame thread's events step, starting every idle client's write included (`events_ms`, median of the last 100 frames: callback; blocking) | — | %.3f ms; %.3f ms | — | — |\n",
              st_cb.median.events_ms, st_bl.median.events_ms);
  std::printf("| events/s sustained to each of %d clients (blocking readers), none dropped | — | %.0f (%llu dropped) | — | — |\n\n", kClients, per_client,
              static_cast<unsigned long long>(dropped));
  std::printf("Above the pipeline is measured per event received: the client's receive time minus `ready_unix_ns`, when the "
              "frame thread was done with perception and touch detection for that frame (both system clock, one machine); the "
              "median over every event at every client. The clients are %d `Client`s of the bench's process, their channels on one "
              "loopback TCP connection. Callback readers (`Client::subscribe_callback`, gRPC's `ClientReadReactor`: the issue's number) "
              "take each event in a function called on the gRPC thread that read it; blocking readers are %d threads, each "
              "in its own `EventStream::next()`. The events step (ready → published) and publish → client are the medians "
              "of the two parts on their own (they need not add up to the median of the whole). The background thread runs at "
              "niceness %d (`background.nice`), the simulator's capture thread (rendering each frame, a camera's work) at %d "
              "(`sim_capture_nice`).\n\n", kClients, kClients, cfg.background.nice, cfg.sim_capture_nice);
  std::printf("Frame arrival → event includes waiting for the frame thread when it is still busy with the previous frame (frames "
              "are never queued: the newest replaces a waiting one, %lld skipped of %lld).\n",
              static_cast<long long>(st_bl.frames_skipped), static_cast<long long>(st_bl.frames_processed + st_bl.frames_skipped));
  return 0;
}
