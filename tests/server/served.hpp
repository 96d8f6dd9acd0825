#pragma once
// The server under test: a Runtime on a frame source and a GrpcServer over it on a free loopback
// port, started in the constructor and stopped (gRPC first, then the Runtime's threads) in the
// destructor.
#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include "sensor/frame_source.hpp"
#include "server/client.hpp"
#include "server/grpc_server.hpp"
#include "server/runtime.hpp"

namespace flowput::test {

// A source (built as fast as next() is called) delivered at `fps` / time_scale() frames a second
// (test_wait.hpp): a recording's real-time pace, slowed as the sanitizers slow the pipeline. The
// frames, their timestamps and the source's status are the inner source's.
class PacedSource final : public sensor::FrameSource {
 public:
  PacedSource(std::unique_ptr<sensor::FrameSource> inner, double fps);
  bool next(sensor::SensorFrame& out) override;
  void restart() override { inner_->restart(); }
  sensor::SourceStatus status() const override { return inner_->status(); }
  std::string describe() const override { return inner_->describe(); }
  double frame_rate_hz() const override { return inner_->frame_rate_hz(); }

 private:
  std::unique_ptr<sensor::FrameSource> inner_;
  std::chrono::steady_clock::duration period_;
  std::chrono::steady_clock::time_point due_;
};

struct Served {
  std::unique_ptr<server::Runtime> rt;
  std::unique_ptr<server::GrpcServer> grpc;
  std::string address;  // host:port as bound

  // g.listen is replaced by 127.0.0.1:0. before_start runs on the Runtime before its threads start
  // (e.g. to register a model before the first frame).
  explicit Served(std::unique_ptr<sensor::FrameSource> src, server::ServerConfig cfg = {}, server::GrpcServerConfig g = {},
                  std::filesystem::path state = {}, const std::function<void(server::Runtime&)>& before_start = {});
  ~Served();
  Served(const Served&) = delete;
  Served& operator=(const Served&) = delete;

  // A client's options for this server: its address, the token, a 30 s deadline (test_wait.hpp's
  // scale applied).
  server::ClientOptions options(std::string token = {}) const;
};

}  // namespace flowput::test
