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
//     stream's OnWriteDone its next; the clients are 20 threads of this process, each with its
//     own Client and a blocking EventStream::next() (as 20 separate applications would read),
//     their channels sharing one loopback TCP connection (gRPC's subchannel pool).
//  2. Throughput: events published straight onto the bus as fast as twenty clients take them
//     without any being dropped (queues large enough); events/s to each client.
// Prints a Markdown section on stdout (scripts/bench.d/90-server.sh).
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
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

}  // namespace

int main() {
  const std::string yaml =
      "name: server_bench\nframes: 100000\ntable: {size: [1.6, 1.0], base: wood}\nobjects:\n"
      "  - {name: car, model: toy_car, path: {waypoints: [[-0.3, 0.0], [0.3, 0.0], [0.3, 0.2], [-0.3, 0.2], [-0.3, 0.0]], speed: 0.1, start: 0.5}}\n"
      "hands:\n  - name: right\n    side: south\n    touches:\n"
      "      - {target: table, top: [0.0, -0.25], start: 1.5, dwell: 1.0}\n"
      "      - {target: table, top: [0.1, -0.25], start: 3.5, dwell: 1.0}\n"
      "      - {target: table, top: [-0.1, -0.25], start: 5.5, dwell: 1.0}\n"
      "      - {target: table, top: [0.0, -0.3], start: 7.5, dwell: 1.0}\n"
      "      - {target: table, top: [0.1, -0.3], start: 9.5, dwell: 1.0}\n"
      "      - {target: table, top: [-0.1, -0.3], start: 11.5, dwell: 1.0}\n";
  auto src = std::make_unique<sensor::SimSource>(sim::parse_scenario(yaml, "server_bench.yaml", "."));
  ServerConfig cfg;
  cfg.events.max_queue = 1 << 20;
  Runtime rt(std::move(src), cfg);
  rt.start();
  GrpcServerConfig g;
  g.listen = "127.0.0.1:0";
  GrpcServer grpc(rt, g);
  const ClientOptions copt{grpc.address(), "", 30};
  Client(copt).register_model_bytes("car", car_ply(), "ply");

  // 1. Latency with the pipeline running.
  std::vector<std::vector<double>> total(kClients), delivery(kClients), touch_total(kClients), touch_delivery(kClients);
  std::vector<std::vector<double>> above(kClients), touch_above(kClients), step(kClients), touch_step(kClients);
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
        if (measuring && e.sequence > 0 && e.kind == EventKind::object_moved) {
          total[c].push_back(static_cast<double>(now - e.frame_arrival_unix_ns) * 1e-6);
          delivery[c].push_back(static_cast<double>(now - e.publish_unix_ns) * 1e-6);
          above[c].push_back(static_cast<double>(now - e.ready_unix_ns) * 1e-6);
          step[c].push_back(static_cast<double>(e.publish_unix_ns - e.ready_unix_ns) * 1e-6);
        }
        if (measuring && e.kind == EventKind::touch) {
          touch_total[c].push_back(static_cast<double>(now - e.frame_arrival_unix_ns) * 1e-6);
          touch_delivery[c].push_back(static_cast<double>(now - e.publish_unix_ns) * 1e-6);
          touch_above[c].push_back(static_cast<double>(now - e.ready_unix_ns) * 1e-6);
          touch_step[c].push_back(static_cast<double>(e.publish_unix_ns - e.ready_unix_ns) * 1e-6);
        }
        received[c] = e.sequence;
      }
    });
  while (rt.bus().subscribers() < kClients) std::this_thread::sleep_for(10ms);
  // touch_ms of the frames with the hand at the table (the simulator's contact ground truth has
  // an entry while the fingertip is near its target): the status' median covers handless frames too.
  std::vector<double> touch_frames_ms;
  std::thread poller([&] {
    std::int64_t last_frame = -1;
    while (measuring) {
      const RuntimeStatus ps = rt.status();
      if (ps.frames_processed != last_frame && !rt.sim_source()->last_frame_truth().contacts.empty()) touch_frames_ms.push_back(ps.last.touch_ms);
      last_frame = ps.frames_processed;
      std::this_thread::sleep_for(5ms);
    }
  });
  std::this_thread::sleep_for(std::chrono::seconds(13));
  measuring = false;
  poller.join();
  std::this_thread::sleep_for(200ms);  // readers finish the event they hold
  const RuntimeStatus st = rt.status();
  std::vector<double> all_total, all_delivery, all_touch_total, all_touch_delivery, all_above, all_touch_above, all_step, all_touch_step;
  for (int c = 0; c < kClients; ++c) {
    all_above.insert(all_above.end(), above[c].begin(), above[c].end());
    all_touch_above.insert(all_touch_above.end(), touch_above[c].begin(), touch_above[c].end());
    all_step.insert(all_step.end(), step[c].begin(), step[c].end());
    all_touch_step.insert(all_touch_step.end(), touch_step[c].begin(), touch_step[c].end());
    all_total.insert(all_total.end(), total[c].begin(), total[c].end());
    all_delivery.insert(all_delivery.end(), delivery[c].begin(), delivery[c].end());
    all_touch_total.insert(all_touch_total.end(), touch_total[c].begin(), touch_total[c].end());
    all_touch_delivery.insert(all_touch_delivery.end(), touch_delivery[c].begin(), touch_delivery[c].end());
  }
  const double pipeline = st.median.total_ms, touch_ms = median(touch_frames_ms);
  const double above_ms = median(all_above), touch_above_ms = median(all_touch_above);

  // 2. Throughput: stop the source's events (no more frames matter), publish as fast as the
  // clients drain, with at most 2000 events in flight per client so nothing is dropped.
  std::vector<Event> batch(100);
  for (auto& e : batch) {
    e.kind = EventKind::object_moved;
    e.object.model_name = "car";
  }
  const std::uint64_t start_seq = rt.bus().published();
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
  (void)start_seq;
  for (auto& r : received)
    while (r < target) std::this_thread::sleep_for(1ms);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double per_client = static_cast<double>(sent) / secs;
  const std::uint64_t dropped = rt.bus().dropped();

  grpc.shutdown();
  rt.stop();
  for (auto& t : readers) t.join();

  std::printf("## Server: event delivery over gRPC (loopback, %d clients)\n\n", kClients);
  std::printf("`server_bench`: `sim:` toy car driving a 1.6 m loop at 10 cm/s in real time, %d clients subscribed on loopback, "
              "%zu move events received over 13 s; a simulated hand touches the table six times meanwhile, %zu touch events "
              "received. The machine was shared with other builds: times are noisy.\n\n",
              kClients, all_total.size(), all_touch_total.size());
  std::printf("| quantity | paper | ours (median) | target | met |\n|---|---|---|---|---|\n");
  std::printf("| frame arrival → event at a client | — | %.2f ms | — | — |\n", median(all_total));
  std::printf("| the pipeline's own time (perception) | 19.9 ms (§8.1) | %.2f ms | — | — |\n", pipeline);
  std::printf("| above the pipeline: pipeline done → event at a client (of it: events step %.3f ms, publish → client %.3f ms) | — | %.3f ms | ≤ 1 ms | %s |\n",
              median(all_step), median(all_delivery), above_ms, above_ms <= 1.0 ? "yes" : "no");
  std::printf("| frame arrival → touch event at a client | — | %.2f ms | — | — |\n", median(all_touch_total));
  std::printf("| touch detection + tracking + regions (`touch_ms`, after perception; %zu frames with the hand at the table) | 0.3 ms (§8.1) | %.2f ms | ≤ 0.3 ms (issue 4) | %s |\n",
              touch_frames_ms.size(), touch_ms, touch_ms <= 0.3 ? "yes" : "no");
  std::printf("| touch events above the pipeline: pipeline done → event at a client (of it: events step %.3f ms, publish → client %.3f ms) | — | %.3f ms | ≤ 1 ms | %s |\n",
              median(all_touch_step), median(all_touch_delivery), touch_above_ms, touch_above_ms <= 1.0 ? "yes" : "no");
  std::printf("| the frame thread's events step, starting every idle client's write included (`events_ms`, median of the last 100 frames) | — | %.3f ms | — | — |\n",
              st.median.events_ms);
  std::printf("| events/s sustained to each of %d clients, none dropped | — | %.0f (%llu dropped) | — | — |\n\n", kClients, per_client,
              static_cast<unsigned long long>(dropped));
  std::printf("Above the pipeline is measured per event received: the client's receive time minus `ready_unix_ns`, when the "
              "frame thread was done with perception and touch detection for that frame (both system clock, one machine); the "
              "median over every event at every client; the clients are %d threads of the bench's process, each with its own `Client` reading with a "
              "blocking `EventStream::next()`, their channels on one loopback TCP connection. The events step (ready → published) and publish → client are the medians "
              "of the two parts on their own (they need not add up to the median of the whole).\n\n", kClients);
  std::printf("Frame arrival → event includes waiting for the frame thread when it is still busy with the previous frame (frames "
              "are never queued: the newest replaces a waiting one, %lld skipped of %lld).\n",
              static_cast<long long>(st.frames_skipped), static_cast<long long>(st.frames_processed + st.frames_skipped));
  return 0;
}
