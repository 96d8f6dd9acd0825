#pragma once
// Waiting in the server tests: the server runs on its own threads, so a test polls for what it
// expects (every 20 ms) until a timeout instead of sleeping a fixed time.
//
// Every wait's length goes through wait_s(): under AddressSanitizer the simulator and the
// pipeline run several times slower than their 30 Hz pacing, so the deadlines (never what is
// asserted) are stretched by time_scale(): FLOWPUT_TEST_TIME_SCALE when set (a factor >= 1,
// scripts/sanitize sets it), else 4 in a build with AddressSanitizer, else 1.
#include <chrono>
#include <cstdlib>
#include <thread>

namespace flowput::test {

#if defined(__SANITIZE_ADDRESS__)
inline constexpr double kSanitizerTimeScale = 4;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
inline constexpr double kSanitizerTimeScale = 4;
#else
inline constexpr double kSanitizerTimeScale = 1;
#endif
#else
inline constexpr double kSanitizerTimeScale = 1;
#endif

// The factor every test wait is stretched by (>= 1).
inline double time_scale() {
  static const double scale = [] {
    const char* env = std::getenv("FLOWPUT_TEST_TIME_SCALE");
    const double v = env ? std::atof(env) : 0;
    return v >= 1 ? v : kSanitizerTimeScale;
  }();
  return scale;
}

// A wait of s seconds in this build: s * time_scale().
inline double wait_s(double s) { return s * time_scale(); }

// The same for a fixed pause (a settle time, a reader's pace).
inline std::chrono::milliseconds wait_ms(long ms) { return std::chrono::milliseconds(static_cast<long>(ms * time_scale())); }

// True as soon as f() is; f() once more at the timeout (seconds, stretched by time_scale()).
template <typename F>
bool eventually(F&& f, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait_s(timeout_s));
  while (std::chrono::steady_clock::now() < end) {
    if (f()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return f();
}

}  // namespace flowput::test
