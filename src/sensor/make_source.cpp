#include "sensor/make_source.hpp"

#include "core/error.hpp"
#include "sensor/replay_source.hpp"
#include "sensor/sim_source.hpp"
#ifdef FLOWPUT_HAVE_OPENNI2
#include "sensor/openni2_source.hpp"
#endif

namespace flowput::sensor {

bool have_openni2() {
#ifdef FLOWPUT_HAVE_OPENNI2
  return true;
#else
  return false;
#endif
}

std::unique_ptr<FrameSource> make_source(const std::string& spec, const SourceOptions& options) {
  const auto colon = spec.find(':');
  const std::string kind = colon == std::string::npos ? spec : spec.substr(0, colon);
  const std::string arg = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (kind == "sim") {
    if (arg.empty()) throw InputError("--source " + spec, "sim: needs a scenario name or YAML file, e.g. sim:toy_car");
    SimSourceConfig cfg;
    cfg.real_time = options.real_time;
    cfg.stop_at_end = options.stop_at_end;
    return std::make_unique<SimSource>(sim::load_scenario(sim::resolve_scenario(arg), options.sim_overrides), cfg);
  }
  if (kind == "replay") {
    if (arg.empty()) throw InputError("--source " + spec, "replay: needs a recorded scene folder, e.g. replay:runs/toy_car");
    ReplaySourceConfig cfg;
    cfg.real_time = options.real_time;
    cfg.loop = options.loop;
    return std::make_unique<ReplaySource>(arg, cfg);
  }
  if (kind == "openni2") {
#ifdef FLOWPUT_HAVE_OPENNI2
    OpenNI2SourceConfig cfg;
    cfg.loop = options.loop;
    return std::make_unique<OpenNI2Source>(arg, cfg);
#else
    throw InputError("--source " + spec, "this build has no OpenNI2 (install libopenni2-dev and configure with FLOWPUT_WITH_OPENNI2=ON)");
#endif
  }
  throw InputError("--source " + spec, "unknown source kind '" + kind + "': use sim:SCENARIO, replay:DIR or openni2:URI");
}

}  // namespace flowput::sensor
