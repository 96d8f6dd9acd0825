// flowput serve: the running system (sensor → perception → events) behind the gRPC API.
#include <csignal>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <optional>

#include "cli/commands.hpp"
#include "core/error.hpp"
#include "calibration/calibration_file.hpp"
#include "core/camera_check.hpp"
#include "sensor/make_source.hpp"
#include "sensor/sim_source.hpp"
#include "server/grpc_server.hpp"
#include "server/projector_output.hpp"
#include "server/request_error.hpp"
#include "server/runtime.hpp"
#include "server/server_config.hpp"
#ifdef FLOWPUT_HAVE_TUIO
#include "server/tuio_output.hpp"
#endif
#ifdef FLOWPUT_HAVE_WEB
#include "web/web_server.hpp"
#endif

namespace flowput::cli {

namespace {

// The learned table of `--table-model F`, checked against the camera it is for: the calibration's
// (the camera that was calibrated, which the frames come from) or a sim: source's own. Throws
// InputError naming F and both cameras when it was made for another (TableModel::load).
std::shared_ptr<const perception::TableModel> load_table_model(const std::string& file,
                                                               const std::optional<calibration::Calibration>& calib,
                                                               const sensor::FrameSource& source,
                                                               const perception::TableModelConfig& cfg) {
  std::optional<CameraModel> camera;
  if (calib) camera = calib->camera;
  else if (const auto* sim = dynamic_cast<const sensor::SimSource*>(&source)) camera = sim->simulator().depth_camera();
  if (!camera) throw UsageError("--table-model " + file + " with " + source.describe() + " needs --calibration calib.yaml (the camera it is for)");
  auto model = std::make_shared<perception::TableModel>(perception::TableModel::load(file, *camera, cfg));
  std::fprintf(stderr, "flowput serve: table model %s loaded (%dx%d, %.0f %% of the image learned)\n", file.c_str(), camera->width,
               camera->height, 100 * model->status().learned_share);
  return model;
}

const char* kServeUsage =
    "usage: flowput serve --source sim:SCENARIO | replay:DIR | openni2:URI [options]\n"
    "Runs the pipeline on the source and serves the API (proto/flowput/v1, docs/API.md) until\n"
    "SIGINT or SIGTERM.\n"
    "  --listen ADDR       host:port (default 127.0.0.1:50151; port 0 picks a free one). An address\n"
    "                      beyond loopback needs --token.\n"
    "  --token T           every call must carry metadata \"authorization: Bearer T\"\n"
    "  --state FILE        keep registered models in FILE (and FILE.models/) across restarts\n"
    "  --config FILE       server settings (YAML, docs/API.md \"Configuration\")\n"
    "  --model NAME=FILE[:unit]  register a model at start (kept in the state like any other)\n"
    "  --regions NAME=FILE the touch regions of --model NAME (a region file, docs/TOUCH.md)\n"
    "  --set KEY=VALUE     sim: a scenario override, e.g. objects[0].path.speed=0.2 (repeatable)\n"
    "  --fast              sim, replay: frames as fast as the pipeline takes them, not in real time (none skipped)\n"
    "  --loop              replay, .oni files: start over after the last frame\n"
    "  --stop-at-end       sim: end (like a recording) after the scenario's frames\n"
    "  --port-file F       write the bound port to F once serving (for scripts and tests)\n"
    "  --render TARGET     draw the projector's output (elements, textures, layers): out.mp4, a\n"
    "                      directory of PNGs, or window:NAME (full screen on that monitor); headless\n"
    "                      EGL for files. With sim: the frame is also the simulated projector's light\n"
    "  --render-fps N      frames per second drawn (default 30)\n"
    "  --latency S         seconds from the sensor's exposure to the light on the table: objects are\n"
    "                      drawn where they will be then (default 0.155, §8.1; 0: no prediction)\n"
    "  --calibration F     the projector model from `flowput calibrate` (calib.yaml); without it\n"
    "                      --render uses the simulator's true projector (sim: only)\n"
    "  --table-model F     the learned table (calib_table_model.bin from `flowput calibrate`):\n"
    "                      perception starts with it instead of learning the table from the first\n"
    "                      frames. Refused when made for another camera (both named): checked against\n"
    "                      the --calibration camera, or a sim: source's own\n"
    "  --tuio HOST:PORT[,x0,y0,x1,y1]  also send touches and objects as TUIO 1.1 (OSC over UDP),\n"
    "                      e.g. 127.0.0.1:3333; x0,y0,x1,y1: the table area (metres) that TUIO's 0..1\n"
    "                      covers (default the table map, -0.8,-0.5,0.8,0.5; or the config file's\n"
    "                      tuio key). Default off (docs/API.md \"TUIO\")\n"
    "  --http HOST:PORT    also serve the web inspector, flowput.js and a WebSocket JSON API there\n"
    "                      (default off; e.g. 127.0.0.1:8080, port 0 picks one; beyond loopback\n"
    "                      it needs --token; docs/WEB.md)\n"
    "  --http-root DIR     the web files (default: those built with flowput)\n"
    "  --http-port-file F  write the bound HTTP port to F once serving\n"
    "  --record-dir DIR    the socket's `record` message (the inspector's Record button) writes\n"
    "                      BOP recordings of the processed frames to DIR/NAME (default: off)\n"
    "  --quiet             no status line every 5 s\n";

int run_serve(const std::vector<std::string>& args) {
  std::string source, state, config, port_file, calibration_file, table_model_file, tuio, http, http_root, http_port_file, record_dir;
  server::ProjectorOutputConfig pcfg;
  std::vector<std::string> models;
  std::map<std::string, std::string> region_files;
  server::GrpcServerConfig gcfg;
  sensor::SourceOptions sopt;
  bool quiet = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--source") source = flag_value(args, i);
    else if (a == "--listen") gcfg.listen = flag_value(args, i);
    else if (a == "--token") gcfg.token = flag_value(args, i);
    else if (a == "--state") state = flag_value(args, i);
    else if (a == "--config") config = flag_value(args, i);
    else if (a == "--model") models.push_back(flag_value(args, i));
    else if (a == "--regions") {
      const std::string& v = flag_value(args, i);
      const auto eq = v.find('=');
      if (eq == std::string::npos || eq == 0) throw UsageError("--regions expects NAME=FILE, got '" + v + "'");
      region_files[v.substr(0, eq)] = v.substr(eq + 1);
    }
    else if (a == "--set") sopt.sim_overrides.push_back(flag_value(args, i));
    else if (a == "--port-file") port_file = flag_value(args, i);
    else if (a == "--render") pcfg.target = flag_value(args, i);
    else if (a == "--render-fps") {
      const std::string& v = flag_value(args, i);
      try {
        pcfg.fps = std::stod(v);
      } catch (const std::exception&) {
        throw UsageError("--render-fps expects a number, got '" + v + "'");
      }
    } else if (a == "--latency") {
      const std::string& v = flag_value(args, i);
      try {
        pcfg.latency_s = std::stod(v);
      } catch (const std::exception&) {
        throw UsageError("--latency expects seconds, got '" + v + "'");
      }
      if (!(pcfg.latency_s >= 0 && pcfg.latency_s <= 1)) throw UsageError("--latency must be 0..1 s, got '" + v + "'");
    } else if (a == "--calibration") calibration_file = flag_value(args, i);
    else if (a == "--table-model") table_model_file = flag_value(args, i);
    else if (a == "--tuio") tuio = flag_value(args, i);
    else if (a == "--http") http = flag_value(args, i);
    else if (a == "--http-root") http_root = flag_value(args, i);
    else if (a == "--http-port-file") http_port_file = flag_value(args, i);
    else if (a == "--record-dir") record_dir = flag_value(args, i);
    else if (a == "--fast") sopt.real_time = false;
    else if (a == "--loop") sopt.loop = true;
    else if (a == "--stop-at-end") sopt.stop_at_end = true;
    else if (a == "--quiet") quiet = true;
    else if (a == "-h" || a == "--help") {
      std::fputs(kServeUsage, stdout);
      return 0;
    } else throw UsageError("unknown option " + a + "\n" + kServeUsage);
  }
  if (source.empty()) throw UsageError(std::string("--source is required\n") + kServeUsage);
  if (gcfg.listen.find(':') == std::string::npos) throw UsageError("--listen expects host:port, got '" + gcfg.listen + "'");
  if (!server::is_loopback(gcfg.listen) && gcfg.token.empty())
    throw UsageError("--listen " + gcfg.listen + " is reachable from other machines: give a --token that every call must carry");
  if (!http.empty() && http.find(':') == std::string::npos) throw UsageError("--http expects host:port, got '" + http + "'");
  if (!http.empty() && !server::is_loopback(http) && gcfg.token.empty())
    throw UsageError("--http " + http + " is reachable from other machines: give a --token that every page and socket must carry");
#ifndef FLOWPUT_HAVE_WEB
  if (!http.empty()) throw UsageError("--http: this flowput was built without the web endpoint (Boost.Beast, libboost-dev)");
#endif

  server::ServerConfig cfg = config.empty() ? server::ServerConfig{} : server::load_server_config(config);
  // Not paced in real time, the source could outrun the frame thread: take every frame instead of
  // replacing a waiting one, so --fast gives the same frames whatever the machine's load.
  if (!sopt.real_time) cfg.lockstep = true;
  // The projector: from the calibration file, else the simulator's true one. The layout keeps
  // elements out of its shadow behind tall objects and off the table beyond its image.
  std::optional<calibration::Calibration> calib;
  if (!calibration_file.empty()) calib = calibration::load_calibration(calibration_file);
  std::unique_ptr<sensor::FrameSource> frames = sensor::make_source(source, sopt);
  if (calib) {
    cfg.background.projector = {calib->projector, calib->T_table_projector};
    cfg.calibrated_camera = calib->camera, cfg.calibration_name = calibration_file;
    // A sim: source's camera is known before its first frame: a calibration of another is refused.
    if (const auto* sim = dynamic_cast<const sensor::SimSource*>(frames.get()))
      if (const std::string diff = camera_difference(calib->camera, sim->simulator().depth_camera()); !diff.empty())
        throw InputError(calibration_file, "is for " + diff + " (" + source + "): calibrate this camera (flowput calibrate)");
  } else if (const auto* sim = dynamic_cast<const sensor::SimSource*>(frames.get())) {
    cfg.background.projector = {sim->simulator().projector_camera(), sim->simulator().T_table_projector()};
  }
  if (!table_model_file.empty()) cfg.table_model = load_table_model(table_model_file, calib, *frames, cfg.pipeline.table_model);
  server::Runtime runtime(std::move(frames), cfg, state);
  for (const std::string& m : models) {
    const auto eq = m.find('=');
    if (eq == std::string::npos || eq == 0) throw UsageError("--model expects NAME=FILE[:unit], got '" + m + "'");
    server::ModelRequest r;
    r.name = m.substr(0, eq);
    r.mesh_path = m.substr(eq + 1);
    if (const auto c = r.mesh_path.rfind(':'); c != std::string::npos && r.mesh_path.find('/', c) == std::string::npos) {
      r.unit = r.mesh_path.substr(c + 1);
      r.mesh_path = r.mesh_path.substr(0, c);
    }
    bool known = false;
    for (const auto& have : runtime.models()) known |= have.name == r.name;
    if (known) continue;  // already in the state file
    if (const auto it = region_files.find(r.name); it != region_files.end()) {
      std::ifstream in(it->second);
      if (!in) throw InputError(it->second, "cannot read the region file");
      r.regions_json.assign(std::istreambuf_iterator<char>(in), {});
    }
    try {
      runtime.register_model(r);
    } catch (const server::RequestError& e) {
      throw InputError("--model " + m, e.what());
    }
  }

  for (const auto& [name, file] : region_files) {
    bool given = false;
    for (const std::string& m : models) given |= m.rfind(name + "=", 0) == 0;
    if (!given) throw UsageError("--regions " + name + "=" + file + ": no --model " + name + "=...");
  }

  // SIGINT / SIGTERM are taken by sigwait below; every thread started from here on has them blocked.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  if (!pcfg.target.empty() && !calib && !runtime.sim_source())
    throw UsageError("--render " + pcfg.target + " with " + source + " needs --calibration calib.yaml (from `flowput calibrate`): only a sim: source knows its projector");
  // --tuio on top of the config file's tuio settings (its area unless the flag gives one).
  std::optional<server::TuioConfig> tuio_cfg = cfg.tuio;
  if (!tuio.empty()) tuio_cfg = server::parse_tuio_spec(tuio, cfg.tuio.value_or(server::TuioConfig{}));
#ifndef FLOWPUT_HAVE_TUIO
  if (tuio_cfg) throw UsageError("--tuio / config tuio: this flowput was built without liblo (liblo-dev), so without TUIO output");
#endif

  runtime.start();
  std::unique_ptr<server::ProjectorOutput> projector;
  if (!pcfg.target.empty()) {
    const CameraModel cam = calib ? calib->projector : runtime.sim_source()->simulator().projector_camera();
    const Pose T = calib ? calib->T_table_projector : runtime.sim_source()->simulator().T_table_projector();
    projector = std::make_unique<server::ProjectorOutput>(runtime, cam, T, pcfg);
    std::fprintf(stderr, "flowput serve: projector %dx%d to %s (%s)\n", cam.width, cam.height, pcfg.target.c_str(), projector->description().c_str());
  }
  server::GrpcServer grpc(runtime, gcfg);
#ifdef FLOWPUT_HAVE_TUIO
  std::unique_ptr<server::TuioOutput> tuio_out;
  if (tuio_cfg) {
    tuio_out = std::make_unique<server::TuioOutput>(runtime, *tuio_cfg);
    std::fprintf(stderr, "flowput serve: TUIO 1.1 to %s (udp), area x %.3f..%.3f m, y %.3f..%.3f m\n", tuio_cfg->target.c_str(), tuio_cfg->x_min,
                 tuio_cfg->x_max, tuio_cfg->y_min, tuio_cfg->y_max);
  }
#endif
#ifdef FLOWPUT_HAVE_WEB
  std::unique_ptr<web::WebServer> web_out;
  if (!http.empty()) {
    web::WebServerConfig wcfg;
    wcfg.listen = http;
    wcfg.token = gcfg.token;
    wcfg.root = http_root;
    wcfg.record_dir = record_dir;
    web_out = std::make_unique<web::WebServer>(runtime, grpc, wcfg);
    std::fprintf(stderr, "flowput serve: web inspector at http://%s/%s\n", web_out->address().c_str(), gcfg.token.empty() ? "" : "?token=...");
    if (!http_port_file.empty()) {
      std::ofstream(http_port_file + ".tmp") << web_out->port() << '\n';
      std::rename((http_port_file + ".tmp").c_str(), http_port_file.c_str());
    }
  }
#endif
  std::fprintf(stderr, "flowput serve: %s on %s, %zu models%s\n", runtime.status().source.description.c_str(), grpc.address().c_str(),
               runtime.models().size(), gcfg.token.empty() ? "" : ", token required");
  if (!port_file.empty()) {
    std::ofstream(port_file + ".tmp") << grpc.port() << '\n';
    std::rename((port_file + ".tmp").c_str(), port_file.c_str());
  }
  int sig = 0;
  while (true) {
    timespec timeout{5, 0};
    sig = sigtimedwait(&signals, nullptr, &timeout);
    if (sig == SIGINT || sig == SIGTERM) break;
    if (!quiet) {
      const server::RuntimeStatus s = runtime.status();
      std::fprintf(stderr, "flowput serve: source %s%s%s, %.1f frames/s, pipeline %.2f ms median, %zu objects, %zu clients%s%s\n",
                   sensor::to_string(s.source.status.state), s.source.status.reason.empty() ? "" : ": ", s.source.status.reason.c_str(),
                   s.frame_rate_hz, s.median.total_ms, s.objects.size(), s.subscribers, s.calibration_error.empty() ? "" : "; ",
                   s.calibration_error.c_str());
    }
  }
  std::fprintf(stderr, "flowput serve: %s, shutting down\n", sig == SIGINT ? "SIGINT" : "SIGTERM");
#ifdef FLOWPUT_HAVE_TUIO
  if (tuio_out) tuio_out->stop();
#endif
#ifdef FLOWPUT_HAVE_WEB
  if (web_out) web_out->shutdown();
#endif
  grpc.shutdown();
  if (projector) projector->stop();
  runtime.stop();
  return 0;
}

}  // namespace

FLOWPUT_COMMAND(serve, "serve", "serve --source sim:S|replay:DIR|openni2:URI [--listen A] [--token T] [--state F] [--config F] [--render OUT] [--calibration F] [--table-model F] [--tuio H:P[,x0,y0,x1,y1]] [--http H:P]",
                "run the system and serve the API", 80, run_serve);

}  // namespace flowput::cli
