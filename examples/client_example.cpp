// client_example: a FlowPut application in a few lines, through the C++ client library.
//
//   flowput serve --source sim:toy_car &
//   client_example [--address 127.0.0.1:50151] [--token T] [--model NAME=FILE[:unit]] [--regions FILE]
//                  [--touches] [--events N] [--push OBJECT]
//
// Registers the model (a path on the server's machine; --regions: its touch region file), prints
// the server's status, then prints the object events — and with --touches the touch events — as
// they come (N of them, 0 = until the stream ends). With --push OBJECT (a
// simulated object's name, sim: source only) it slides that object across the table meanwhile,
// so there is something to see.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "server/client.hpp"

using namespace flowput;
using namespace flowput::server;

int main(int argc, char** argv) {
  ClientOptions opt;
  std::string model, push, regions;
  long events = 0;
  bool touches = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "client_example: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--address") opt.address = value();
    else if (a == "--token") opt.token = value();
    else if (a == "--model") model = value();
    else if (a == "--events") events = std::stol(value());
    else if (a == "--push") push = value();
    else if (a == "--regions") regions = value();
    else if (a == "--touches") touches = true;
    else {
      std::fprintf(stderr,
                   "usage: client_example [--address A] [--token T] [--model NAME=FILE[:unit]] [--regions FILE] [--touches] [--events N] "
                   "[--push OBJECT]\n");
      return 2;
    }
  }
  try {
    Client client(opt);
    if (!model.empty()) {
      const auto eq = model.find('=');
      std::string file = model.substr(eq + 1), unit = "m";
      if (const auto c = file.rfind(':'); c != std::string::npos && file.find('/', c) == std::string::npos) {
        unit = file.substr(c + 1);
        file = file.substr(0, c);
      }
      std::string regions_text;
      if (!regions.empty()) {
        std::ifstream in(regions);
        if (!in) {
          std::fprintf(stderr, "client_example: cannot read %s\n", regions.c_str());
          return 1;
        }
        std::stringstream ss;
        ss << in.rdbuf();
        regions_text = ss.str();
      }
      const ModelInfo m = client.register_model_file(model.substr(0, eq), file, unit, false, regions_text);
      std::printf("registered model %d '%s': %zu triangles, %.3f m across, %zu touch regions\n", m.id, m.name.c_str(), m.triangles,
                  m.bounds.size().norm(), m.regions.regions.size());
    }
    const RuntimeStatus s = client.status();
    std::printf("server: source %s (%s), %.1f frames/s, pipeline %.2f ms median, %zu models, %zu objects tracked\n",
                s.source.description.c_str(), sensor::to_string(s.source.status.state), s.frame_rate_hz, s.median.total_ms, s.models,
                s.objects.size());
    std::thread pusher;
    bool stop = false;
    if (!push.empty())
      pusher = std::thread([&] {
        for (int k = 0; !stop && k < 300; ++k) {
          client.set_object_pose(push, planar_pose(-0.3f + 0.002f * static_cast<float>(k), 0.2f, 0, 0));
          std::this_thread::sleep_for(std::chrono::milliseconds(33));
        }
      });
    auto stream = client.subscribe(true, true, touches);
    Event e;
    for (long n = 0; (events == 0 || n < events) && stream->next(e); ++n) {
      if (e.kind == EventKind::touch) {
        const TouchInfo& t = e.touch;
        const std::string where = t.object_id ? "object " + std::to_string(t.object_id) + " (" + t.model_name + ")" : "the table";
        std::printf("#%llu touch %-4s id %d on %s region '%s' at x %.3f y %.3f z %.3f m\n", static_cast<unsigned long long>(e.sequence),
                    to_string(t.phase), t.touch_id, where.c_str(), t.region.c_str(), t.point_table.x(), t.point_table.y(), t.point_table.z());
        std::fflush(stdout);
        continue;
      }
      const auto t = e.object.T_table_object.translation();
      std::printf("#%llu %-17s object %d (%s) at x %.3f y %.3f m, confidence %.2f%s\n", static_cast<unsigned long long>(e.sequence),
                  to_string(e.kind), e.object.object_id, e.object.model_name.c_str(), t.x(), t.y(), e.object.confidence,
                  e.object.moving ? ", moving" : "");
      std::fflush(stdout);
    }
    stop = true;
    if (pusher.joinable()) pusher.join();
    if (auto err = stream->error()) std::fprintf(stderr, "stream ended: %s\n", err->what());
  } catch (const ClientError& e) {
    std::fprintf(stderr, "client_example: %s\n", e.what());
    return 1;
  }
  return 0;
}
