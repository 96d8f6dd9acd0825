#include "apps/demos.hpp"

#include <fstream>
#include <sstream>

#include "apps/car_configurator.hpp"
#include "apps/content.hpp"
#include "apps/photo_browser.hpp"
#include "core/error.hpp"
#include "sim/shapes.hpp"
#include "touch/touch_regions.hpp"

namespace flowput::apps {

namespace {

touch::RegionSet load_regions(const std::string& model) {
  const auto file = sim::scenario_dir() / "regions" / (model + ".regions.json");
  std::ifstream in(file);
  if (!in) throw InputError(file.string(), "cannot open the touch-region file");
  std::stringstream ss;
  ss << in.rdbuf();
  return touch::parse_regions(ss.str(), file.string());
}

}  // namespace

DemoSetup relief_demo(const std::vector<std::string>& overrides) {
  DemoSetup d;
  d.scenario = sim::load_scenario(sim::resolve_scenario("relief_demo"), overrides);
  const touch::RegionSet regions = load_regions("relief_map");
  const TriangleMesh mesh = sim::make_shape("relief_map");
  d.app = std::make_unique<PhotoBrowser>(relief_landmarks(mesh, regions), relief_texture(mesh), context_map());
  d.config.regions["relief_map"] = regions;
  d.config.actions.push_back({5.6, "pin peak"});
  return d;
}

DemoSetup car_demo(const std::vector<std::string>& overrides) {
  DemoSetup d;
  d.scenario = sim::load_scenario(sim::resolve_scenario("car_demo"), overrides);
  const touch::RegionSet regions = load_regions("toy_car");
  const TriangleMesh mesh = sim::make_shape("toy_car");
  d.app = std::make_unique<CarConfigurator>(mesh, regions);
  d.config.regions["toy_car"] = regions;
  d.config.view_fov_deg = 24;  // the car is small: the user looks at it
  d.config.view_target = {-0.05f, 0.02f, 0};
  // The palette opens after the roof touch (1.4 s) and the tire touch (4.4 s); the second hand
  // picks a swatch on it wherever the layout put it.
  d.config.element_touches.push_back({2.9, "palette", {0.125f, 0.65f}, "picker", 0.5});
  d.config.element_touches.push_back({5.9, "palette", {0.625f, 0.65f}, "picker", 0.5});
  return d;
}

DemoSetup make_demo(const std::string& name, const std::vector<std::string>& overrides) {
  if (name == "relief") return relief_demo(overrides);
  if (name == "car") return car_demo(overrides);
  throw InputError("demo", "unknown demo '" + name + "' (known: relief, car)");
}

}  // namespace flowput::apps
