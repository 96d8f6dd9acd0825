#include "sensor/frame_source.hpp"

namespace flowput::sensor {

const char* to_string(SourceState s) {
  switch (s) {
    case SourceState::running: return "running";
    case SourceState::ended: return "ended";
    case SourceState::failed: return "failed";
  }
  return "?";
}

}  // namespace flowput::sensor
