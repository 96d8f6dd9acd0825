#pragma once
// Waiting in the server tests: the server runs on its own threads, so a test polls for what it
// expects (every 20 ms) until a timeout instead of sleeping a fixed time.
#include <chrono>
#include <thread>

namespace flowput::test {

// True as soon as f() is; f() once more at the timeout (seconds).
template <typename F>
bool eventually(F&& f, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (f()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return f();
}

}  // namespace flowput::test
