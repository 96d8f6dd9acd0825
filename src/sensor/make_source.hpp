#pragma once
// "sim:SCENARIO", "replay:DIR", "openni2:URI" → a FrameSource (the `flowput serve --source` text).
#include <memory>
#include <string>
#include <vector>

#include "sensor/frame_source.hpp"

namespace flowput::sensor {

struct SourceOptions {
  bool real_time = true;                 // sim and replay: pace at the frame rate
  bool loop = false;                     // replay and .oni files: start over at the end
  bool stop_at_end = false;              // sim: end after the scenario's frames
  std::vector<std::string> sim_overrides;  // sim: scenario "key.path=value" overrides
};

// Throws InputError naming the spec for an unknown kind ("use sim:, replay: or openni2:"),
// openni2: in a build without OpenNI2, or what the source itself throws (a scenario or
// recording that does not load).
std::unique_ptr<FrameSource> make_source(const std::string& spec, const SourceOptions& options = {});

// Whether this build has OpenNI2.
bool have_openni2();

}  // namespace flowput::sensor
