#pragma once
// Real-time pacing of a source: frame k is due at start + k / rate. Not thread-safe.
#include <chrono>
#include <cstdint>
#include <thread>

namespace flowput::sensor {

class Pacer {
 public:
  void reset() { start_ = std::chrono::steady_clock::now(); }
  // Sleeps until `time_s` after the reset (no-op when that is past).
  void wait_until(double time_s) const {
    std::this_thread::sleep_until(start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(time_s)));
  }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

}  // namespace flowput::sensor
