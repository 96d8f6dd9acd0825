#pragma once
// The shipped demos (`flowput demo relief|car`, docs/DEMO.md): a scenario, its app and the loop's
// script, ready for DemoLoop.
#include <memory>
#include <string>
#include <vector>

#include "apps/app.hpp"
#include "apps/demo_loop.hpp"
#include "sim/scenario.hpp"

namespace flowput::apps {

struct DemoSetup {
  sim::Scenario scenario;
  std::unique_ptr<App> app;
  DemoConfig config;
};

// §6.1: scenarios/relief_demo.yaml with the photo browser over the relief map's regions
// (scenarios/regions/relief_map.regions.json); the script pins the summit's photo at 5.6 s.
// `overrides` as sim::load_scenario's ("hands[0].touches[0].start=0.9").
DemoSetup relief_demo(const std::vector<std::string>& overrides = {});

// §6.2: scenarios/car_demo.yaml with the car configurator over the toy car's regions
// (scenarios/regions/toy_car.regions.json); the script touches palette swatches.
DemoSetup car_demo(const std::vector<std::string>& overrides = {});

// "relief" or "car"; anything else is an InputError listing both.
DemoSetup make_demo(const std::string& name, const std::vector<std::string>& overrides = {});

}  // namespace flowput::apps
