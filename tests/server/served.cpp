#include "served.hpp"

#include <algorithm>

#include <thread>

#include "test_wait.hpp"

namespace flowput::test {

PacedSource::PacedSource(std::unique_ptr<sensor::FrameSource> inner, double fps)
    : inner_(std::move(inner)),
      period_(std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(wait_s(1 / fps)))),
      due_(std::chrono::steady_clock::now()) {}

bool PacedSource::next(sensor::SensorFrame& out) {
  std::this_thread::sleep_until(due_);
  due_ = std::max(due_ + period_, std::chrono::steady_clock::now() - period_);
  return inner_->next(out);
}

Served::Served(std::unique_ptr<sensor::FrameSource> src, server::ServerConfig cfg, server::GrpcServerConfig g, std::filesystem::path state,
               const std::function<void(server::Runtime&)>& before_start) {
  g.listen = "127.0.0.1:0";
  rt = std::make_unique<server::Runtime>(std::move(src), std::move(cfg), std::move(state));
  if (before_start) before_start(*rt);
  rt->start();
  grpc = std::make_unique<server::GrpcServer>(*rt, std::move(g));
  address = grpc->address();
}

Served::~Served() {
  grpc->shutdown();
  rt->stop();
}

server::ClientOptions Served::options(std::string token) const { return {address, std::move(token), wait_s(30)}; }

}  // namespace flowput::test
