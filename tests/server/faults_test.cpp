// Faults the running server must survive, each against what it guarantees: a recording whose
// files are truncated or vanish while it plays, a camera lost mid-stream that comes back, the
// server's state killed with SIGKILL while models are registered (the state file written to a
// temporary file, synced and renamed), and a client that sends 100 MB. The server keeps serving
// what it can and says what happened. (A full disk while recording: io's
// BopSceneTest.AFullDiskLosesOnlyTheFrameBeingWritten and the CLI tests cli_record_full_disk*.)
//
// This file replaces libc's write() and rename() for the whole test binary (below, for the
// SIGKILL test's exact kill points); outside that test's child process they are the system calls.
#include <gtest/gtest.h>

#include <grpcpp/grpcpp.h>
#include <signal.h>
#include <fcntl.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "flowput/v1/models.grpc.pb.h"
#include "flowput/v1/status.grpc.pb.h"
#include "io/bop_scene.hpp"
#include "io/mesh_io.hpp"
#include "sensor/fault_source.hpp"
#include "sensor/replay_source.hpp"
#include "sensor/sim_source.hpp"
#include "server/client.hpp"
#include "server/grpc_server.hpp"
#include "server/model_registry.hpp"
#include "server/runtime.hpp"
#include "sim/shapes.hpp"
#include "served.hpp"
#include "test_wait.hpp"

namespace fs = std::filesystem;
namespace v1 = ::flowput::v1;
using namespace flowput;
using namespace flowput::server;
using namespace std::chrono_literals;
using flowput::test::eventually;
using flowput::test::Served;

namespace {

fs::path temp_path(const std::string& name) {
  return fs::temp_directory_path() / ("flowput_faults_test_" + name + "_" + std::to_string(::getpid()));
}

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

// A mesh's PLY bytes, as an application sends them.
std::string ply_bytes(const TriangleMesh& m) {
  const fs::path p = temp_path("mesh") += ".ply";
  save_ply(p.string(), m);
  std::string bytes = read_bytes(p);
  fs::remove(p);
  return bytes;
}

// The toy car at rest on the bare table.
sim::Scenario car_scenario(int frames) {
  return sim::parse_scenario("name: faults_test\nframes: " + std::to_string(frames) +
                                 "\ntable: {size: [1.6, 1.0], base: wood}\nobjects:\n  - {name: car, model: toy_car, pose: [0.0, 0.05, 0]}\n",
                             "faults_test.yaml", fs::temp_directory_path());
}

std::unique_ptr<sensor::SimSource> car_source() {
  sensor::SimSourceConfig c;
  c.real_time = true;
  return std::make_unique<sensor::SimSource>(car_scenario(100000), c);
}

std::string depth_file(const fs::path& dir, int id) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06d.png", id);
  return (dir / "depth" / buf).string();
}

}  // namespace

// A replay whose frames 20-29 are cut short after it was opened, and whose whole folder is
// deleted while it plays (at frame ≈ 50 of 90): every frame is either delivered or counted bad,
// the status names the file, the car stays tracked through the gaps, the recording ends, and the
// server answers calls throughout. The recording plays at its 30 Hz in lockstep
// (ServerConfig::lockstep): the source reads a frame only once the pipeline has taken the one
// before, so the 40 frames delivered before the deletion are 40 frames through the pipeline
// whatever its speed (about 2 frames/s under the sanitizers, where a replay that skips frames
// delivered its 40 before the car was recognised).
TEST(ServerFaults, ReplayWhoseFilesAreTruncatedOrVanishMidRun) {
  const fs::path dir = temp_path("replay");
  const fs::path state = temp_path("replay_state") += ".json";
  fs::remove_all(dir);
  constexpr int kFrames = 90;
  {
    const sim::Simulator sim(car_scenario(kFrames));
    BopSceneWriter w(dir, sim.scene_info());
    for (int k = 0; k < kFrames; ++k) w.write(sim.frame(k));
    w.finish();
    ModelRegistry reg(state);  // the car from the state file: recognised from the first frames
    ModelRequest r;
    r.name = "car";
    r.mesh_data = ply_bytes(sim::make_shape("toy_car"));
    r.format = "ply";
    reg.add(r);
  }
  sensor::ReplaySourceConfig rc;
  rc.real_time = true;  // the recorded 30 Hz, or the pipeline's pace when that is slower (lockstep)
  auto replay = std::make_unique<sensor::ReplaySource>(dir, rc);
  for (int k = 20; k < 30; ++k) {
    const std::string bytes = read_bytes(depth_file(dir, k));
    std::ofstream(depth_file(dir, k), std::ios::binary | std::ios::trunc).write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 3));
  }
  ServerConfig cfg;
  cfg.lockstep = true;
  Served s(std::move(replay), cfg, {}, state);
  Client client(s.options());
  ASSERT_TRUE(eventually([&] { return client.status().source.status.frames >= 40; }, 30));
  RuntimeStatus st = client.status();
  EXPECT_EQ(st.source.status.bad_frames, 10) << "the ten truncated frames, skipped";
  EXPECT_EQ(st.frames_skipped, 0) << "lockstep: every delivered frame reaches the pipeline";
  EXPECT_NE(st.source.status.last_error.find(dir.string()), std::string::npos) << st.source.status.last_error;
  EXPECT_EQ(st.source.status.state, sensor::SourceState::running);
  ASSERT_EQ(st.objects.size(), 1u) << "the car is tracked over the skipped frames";
  const int id = st.objects[0].object_id;
  fs::remove_all(dir);  // the recording vanishes mid-run
  ASSERT_TRUE(eventually([&] { return client.status().source.status.state == sensor::SourceState::ended; }, 30));
  st = client.status();
  EXPECT_EQ(st.source.status.frames + st.source.status.bad_frames, kFrames) << "each frame delivered or counted bad";
  EXPECT_GT(st.source.status.bad_frames, 10) << "frames after the deletion are bad";
  EXPECT_NE(st.source.status.last_error.find(dir.string()), std::string::npos) << st.source.status.last_error;
  ASSERT_EQ(st.objects.size(), 1u);
  EXPECT_EQ(st.objects[0].object_id, id);
  // Still serving: calls answer, and a restart of the vanished recording is refused or ends.
  EXPECT_EQ(client.list_models().size(), 1u);
  try {
    client.restart_source();
  } catch (const ClientError& e) {
    EXPECT_NE(e.message().find(dir.string()), std::string::npos) << e.what();
  }
  EXPECT_TRUE(eventually([&] { return client.status().source.status.state != sensor::SourceState::running; }, 30));
  EXPECT_EQ(client.list_models().size(), 1u);
  fs::remove_all(state.string() + ".models");
  fs::remove(state);
}

// The camera is lost for frames 150-209 (2 s at 30 Hz: next() throws SourceLost, the injected
// fault of sensor/fault_source.hpp) and comes back. While it is away the status says so (the
// source stalls, last_error names the lost frame) and the server answers calls; the tracked car
// keeps its state; when frames come back they are processed again and the car keeps its id.
TEST(ServerFaults, CameraLostMidStreamAndBack) {
  sensor::FaultPlan plan;
  plan.lost_frames = {{150, 209}};  // from 5 s on: the car is recognised before
  sensor::SimSourceConfig c;
  c.real_time = false;  // paced by PacedSource: 30 Hz, slower under the sanitizers
  auto faulty = std::make_unique<sensor::FaultSource>(std::make_unique<sensor::SimSource>(car_scenario(100000), c), plan);
  const sensor::FaultSource* fault = faulty.get();
  ServerConfig cfg;
  cfg.stall_after_s = flowput::test::wait_s(0.3);  // 9 frame periods
  Served s(std::make_unique<flowput::test::PacedSource>(std::move(faulty), 30), cfg);
  Client client(s.options());
  client.register_model_bytes("car", ply_bytes(sim::make_shape("toy_car")), "ply");
  ASSERT_TRUE(eventually([&] { return client.status().objects.size() == 1; }, 30));
  const int id = client.status().objects[0].object_id;
  ASSERT_LT(fault->camera_frames(), 150) << "the car took the whole 5 s to be recognised";
  ASSERT_TRUE(eventually([&] { return fault->camera_frames() > 160; }, 30));
  ASSERT_LT(fault->camera_frames(), 200) << "too slow to look while the camera is away";
  ASSERT_TRUE(eventually([&] { return client.status().source.stalled; }, 5));
  RuntimeStatus st = client.status();
  EXPECT_NE(st.source.status.last_error.find("camera lost"), std::string::npos) << st.source.status.last_error;
  EXPECT_GT(st.source.status.bad_frames, 0);
  EXPECT_EQ(st.objects.size(), 1u) << "the tracked car is kept while the camera is away";
  EXPECT_EQ(client.list_models().size(), 1u);
  const std::int64_t frames = st.frames_processed;
  ASSERT_TRUE(eventually([&] { return client.status().frames_processed > frames + 15; }, 30)) << "frames came back";
  st = client.status();
  EXPECT_FALSE(st.source.stalled);
  EXPECT_EQ(st.source.status.bad_frames, 60) << "exactly the lost frames";
  EXPECT_EQ(st.source.status.state, sensor::SourceState::running);
  ASSERT_EQ(st.objects.size(), 1u);
  EXPECT_EQ(st.objects[0].object_id, id) << "the same car after the camera came back";
}

namespace {

// Where the registering child below kills itself (SIGKILL): in the middle of the mesh file's
// write (half its bytes on disk), in the middle of the state file's write (half of it written, to
// whatever file the state is written into), with the state's new contents written but not yet
// renamed over it, or right after that rename. Set in the parent before fork(), read in the child
// by the write() and rename() below. none: never (the parent kills it from outside).
enum class KillAt { none, mesh_write, state_write, state_before_rename, state_after_rename };
const char* const kKillNames[] = {"from outside", "mid mesh write", "mid state write", "state written, not renamed", "state renamed"};
std::atomic<KillAt> g_kill_at{KillAt::none};
std::atomic<bool> g_armed{false};  // set by the child for its last registration
char g_state_path[512];            // the state file's path (fixed before fork: no allocation in write())

bool fd_is(int fd, bool state_file) {
  char link[64], target[1024];
  std::snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
  const ssize_t n = ::readlink(link, target, sizeof target - 1);
  if (n <= 0) return false;
  target[n] = 0;
  // The state file or any file beside it named after it (STATE.tmp); a mesh in STATE.models/.
  const bool in_models = std::strstr(target, ".models/") != nullptr;
  return state_file ? !in_models && std::strncmp(target, g_state_path, std::strlen(g_state_path)) == 0
                    : in_models && std::strncmp(target, g_state_path, std::strlen(g_state_path)) == 0;
}

[[noreturn]] void die() {
  ::kill(::getpid(), SIGKILL);
  for (;;) ::pause();
}

}  // namespace

// The libc calls the registry's writes go through (io/atomic_file.cpp, and any std::ofstream),
// replaced in this test binary: outside an armed child they are the system calls themselves.
extern "C" ssize_t write(int fd, const void* buf, size_t n) {
  if (g_armed.load(std::memory_order_relaxed)) {
    const KillAt k = g_kill_at.load();
    if ((k == KillAt::mesh_write || k == KillAt::state_write) && n > 1 && fd_is(fd, k == KillAt::state_write)) {
      (void)::syscall(SYS_write, fd, buf, n / 2);
      die();
    }
  }
  return ::syscall(SYS_write, fd, buf, n);
}

extern "C" int rename(const char* from, const char* to) noexcept {
  const bool state = g_armed.load(std::memory_order_relaxed) && std::strcmp(to, g_state_path) == 0;
  if (state && g_kill_at.load() == KillAt::state_before_rename) die();
  const int r = static_cast<int>(::syscall(SYS_renameat, AT_FDCWD, from, AT_FDCWD, to));
  if (state && g_kill_at.load() == KillAt::state_after_rename) die();
  return r;
}

namespace {

// A child process that registers model after model in the state file's registry (the server's
// ModelRegistry: each add() writes the mesh, then the state file) and writes each acknowledged
// id to `ack_fd` as "name id\n". With a kill point it arms it after `before_kill` registrations
// and dies inside the next one; without, it registers up to 12 and waits to be killed.
[[noreturn]] void register_until_killed(const fs::path& state, int first, int before_kill, int ack_fd) {
  try {
    ModelRegistry reg(state);
    for (int k = first; k < first + 12; ++k) {  // rounds of at most 12: under the 64 models a registry holds
      if (g_kill_at.load() != KillAt::none && k - first == before_kill) g_armed = true;
      ModelRequest r;
      r.name = "box" + std::to_string(k);
      r.mesh_data = ply_bytes(sim::box(0.04f + 0.002f * static_cast<float>(k % 20), 0.05f, 0.03f));
      r.format = "ply";
      const int id = reg.add(r).info.id;
      const std::string line = r.name + " " + std::to_string(id) + "\n";
      if (::write(ack_fd, line.data(), line.size()) != static_cast<ssize_t>(line.size())) ::_exit(3);
      if (g_armed) ::_exit(4);  // armed, and the registration went through without reaching the kill point
    }
  } catch (...) {
    ::_exit(2);
  }
  for (;;) ::pause();
}

}  // namespace

// The server's state is killed with SIGKILL while model after model is registered (each
// registration loads the mesh, writes it and then the state file) and read again after each
// kill, as a restarted server reads it: every model whose registration was acknowledged is there,
// under its id, every listed model loads, and the state file always reads. Eight kills: four at
// each step of a registration's writes (inside the mesh's write, inside the state's write, before
// and after the rename that replaces the state), made exact by the write() and rename() above,
// and four from outside, right after the k-th acknowledgement (k random, 1-4), wherever the next
// registration is then. Before one restart the temporary file a kill in the middle of a write
// leaves (STATE.tmp, half a JSON document) is planted: it is ignored.
TEST(ServerFaults, KilledWithSigkillWhileWritingItsStateLosesNoModel) {
  const fs::path state = temp_path("killed_state") += ".json";
  fs::remove(state);
  fs::remove_all(state.string() + ".models");
  ASSERT_LT(state.string().size(), sizeof g_state_path);
  std::snprintf(g_state_path, sizeof g_state_path, "%s", state.c_str());
  const std::vector<KillAt> kills = {KillAt::mesh_write, KillAt::state_write, KillAt::state_before_rename, KillAt::state_after_rename,
                                     KillAt::none,       KillAt::none,        KillAt::none,                KillAt::none};
  std::map<std::string, int> acknowledged;  // name → id
  std::mt19937 rng(22);
  int next = 0;
  for (size_t round = 0; round <= kills.size(); ++round) {
    SCOPED_TRACE("restart " + std::to_string(round) + (round > 0 ? std::string(" after a kill ") + kKillNames[static_cast<int>(kills[round - 1])] : ""));
    if (round == 5) std::ofstream(state.string() + ".tmp") << "{\"format_version\": 1, \"models\": [{\"id\": ";
    {
      ModelRegistry restarted(state);  // throws (and fails the test) when the state does not read
      std::map<std::string, int> listed;
      for (const ModelInfo& m : restarted.list()) listed[m.name] = m.id;
      EXPECT_EQ(restarted.take_startup_models().size(), listed.size()) << "every listed model loads";
      for (const auto& [name, id] : acknowledged) {
        ASSERT_TRUE(listed.count(name)) << name << " was acknowledged before the kill and is gone";
        EXPECT_EQ(listed[name], id) << name;
      }
      next = 100 * static_cast<int>(round);  // fresh names
    }
    if (round == kills.size()) break;
    const KillAt kill_at = kills[round];
    const int k = std::uniform_int_distribution<int>(1, 4)(rng);  // acknowledgements before the kill
    int pipe_fd[2];
    ASSERT_EQ(::pipe(pipe_fd), 0);
    g_kill_at = kill_at;
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(pipe_fd[0]);
      register_until_killed(state, next, k, pipe_fd[1]);
    }
    g_kill_at = KillAt::none;
    ::close(pipe_fd[1]);
    std::string buffer;
    int acks = 0;
    char chunk[256];
    while (kill_at != KillAt::none || acks < k) {
      const ssize_t n = ::read(pipe_fd[0], chunk, sizeof chunk);
      if (n <= 0) break;  // the child died (its kill point) or ended
      buffer.append(chunk, static_cast<size_t>(n));
      acks = static_cast<int>(std::count(buffer.begin(), buffer.end(), '\n'));
    }
    if (kill_at == KillAt::none) ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
    for (ssize_t n; (n = ::read(pipe_fd[0], chunk, sizeof chunk)) > 0;) buffer.append(chunk, static_cast<size_t>(n));
    ::close(pipe_fd[0]);
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)
        << "the registering process was not killed " << kKillNames[static_cast<int>(kill_at)] << " (exit status "
        << (WIFEXITED(status) ? WEXITSTATUS(status) : -1) << "; 4: the kill point was never reached)";
    std::istringstream lines(buffer);
    std::string name;
    int id = 0;
    int got = 0;
    while (lines >> name >> id) acknowledged[name] = id, ++got;
    if (kill_at == KillAt::none)
      EXPECT_GE(got, k) << "acknowledged before the kill";
    else
      EXPECT_EQ(got, k) << "acknowledged before the kill";
  }
  EXPECT_GE(acknowledged.size(), 8u) << "registrations between the kills";
  fs::remove_all(state.string() + ".models");
  fs::remove(state);
  fs::remove(state.string() + ".tmp");
}

// GetStatus.requests_too_large: the requests the server refused for their size.
std::uint64_t requests_too_large(const std::string& address) {
  auto stub = v1::Status::NewStub(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  grpc::ClientContext ctx;
  v1::GetStatusResponse resp;
  const grpc::Status st = stub->GetStatus(&ctx, v1::GetStatusRequest{}, &resp);
  if (!st.ok()) ADD_FAILURE() << "GetStatus: " << st.error_message();
  return resp.requests_too_large();
}

// A raw RegisterModel call (no client library: it refuses to send what the server would refuse).
grpc::Status register_raw(const std::string& address, const std::string& name, const std::string& mesh_data) {
  auto stub = v1::Models::NewStub(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  grpc::ClientContext ctx;
  v1::RegisterModelRequest req;
  req.set_name(name);
  req.set_format("ply");
  req.set_mesh_data(mesh_data);
  v1::RegisterModelResponse resp;
  return stub->RegisterModel(&ctx, req, &resp);
}

// A client sends a 100 MB RegisterModel request. Over a raw channel it reaches the server, which
// refuses it (RESOURCE_EXHAUSTED, the message naming the limit) before reading it into a model
// and counts it in its status; the client library refuses to send it at all (not counted: the
// server never sees it). The server goes on serving: the same client registers a real model
// next, and it is recognised.
TEST(ServerFaults, HundredMegabyteMessageIsRefusedAndTheServerServesOn) {
  Served s(car_source());
  const std::string huge(100u << 20, 'x');
  Client client(s.options());
  EXPECT_EQ(requests_too_large(s.address), 0u);
  const grpc::Status st = register_raw(s.address, "huge", huge);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << st.error_message();
  EXPECT_NE(st.error_message().find("larger than the server's limit of " + std::to_string(GrpcServerConfig{}.max_message_bytes)),
            std::string::npos)
      << st.error_message();
  EXPECT_EQ(requests_too_large(s.address), 1u) << "the refusal is in the status";
  try {
    client.register_model_bytes("huge", huge, "ply");
    ADD_FAILURE() << "a 100 MB mesh was accepted";
  } catch (const ClientError& e) {
    EXPECT_EQ(e.code_name(), "RESOURCE_EXHAUSTED") << e.what();
  }
  EXPECT_EQ(requests_too_large(s.address), 1u) << "the client library sent it after all";
  EXPECT_TRUE(client.list_models().empty()) << "nothing half-registered";
  client.register_model_bytes("car", ply_bytes(sim::make_shape("toy_car")), "ply");
  EXPECT_TRUE(eventually([&] { return client.status().objects.size() == 1; }, 30)) << "the server serves on";
  EXPECT_EQ(requests_too_large(s.address), 1u);
}

// The two limits, small: a request within max_message_bytes reaches its handler (a broken mesh:
// INVALID_ARGUMENT naming it), one between the limits is refused by the server and counted, one
// above gRPC's transport limit is refused by gRPC alone (the server never sees it: not counted).
TEST(ServerFaults, ARequestAboveTheLimitIsCountedUpToTheTransportLimit) {
  GrpcServerConfig g;
  g.max_message_bytes = 1u << 20;
  g.transport_max_message_bytes = 2u << 20;
  Served s(car_source(), {}, g);
  Client client(s.options());
  const grpc::Status within = register_raw(s.address, "within", std::string(g.max_message_bytes - 1024, 'x'));
  EXPECT_EQ(within.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << within.error_message();
  EXPECT_EQ(requests_too_large(s.address), 0u);
  const size_t between_bytes = (3u << 20) / 2;
  const grpc::Status between = register_raw(s.address, "between", std::string(between_bytes, 'x'));
  EXPECT_EQ(between.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << between.error_message();
  EXPECT_NE(between.error_message().find("larger than the server's limit of " + std::to_string(g.max_message_bytes)), std::string::npos)
      << between.error_message();
  EXPECT_EQ(requests_too_large(s.address), 1u);
  const grpc::Status above = register_raw(s.address, "above", std::string(3u << 20, 'x'));
  EXPECT_EQ(above.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << above.error_message();
  EXPECT_NE(above.error_message().find("larger than max"), std::string::npos) << "gRPC's own refusal: " << above.error_message();
  EXPECT_EQ(requests_too_large(s.address), 1u);
  EXPECT_TRUE(client.list_models().empty());
}
