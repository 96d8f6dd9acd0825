// The sources against what they stand for: SimSource's frames are the simulator's, ReplaySource's
// are the recording's, both report their end and restart, a damaged recording names the file and
// the source goes on, and OpenNI2 without a device says so.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>

#include "core/error.hpp"
#include "io/bop_scene.hpp"
#include "sensor/make_source.hpp"
#include "sensor/replay_source.hpp"
#include "sensor/sim_source.hpp"
#ifdef FLOWPUT_HAVE_OPENNI2
#include "sensor/openni2_source.hpp"
#endif

namespace fs = std::filesystem;
using namespace flowput;
using namespace flowput::sensor;

namespace {

sim::Scenario small_scenario(int frames) {
  return sim::load_scenario(sim::resolve_scenario("toy_car"), {"frames=" + std::to_string(frames)});
}

// A recording of `frames` simulated frames in a fresh folder.
fs::path record(const std::string& name, int frames) {
  const fs::path dir = fs::temp_directory_path() / ("flowput_sensor_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  sim::Simulator sim(small_scenario(frames));
  BopSceneWriter w(dir, sim.scene_info());
  for (int k = 0; k < frames; ++k) w.write(sim.frame(k));
  w.finish();
  return dir;
}

std::string depth_file(const fs::path& dir, int id) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06d.png", id);
  return (dir / "depth" / buf).string();
}

}  // namespace

TEST(SimSource, FramesAreTheSimulatorsAndEndAndRestart) {
  SimSourceConfig cfg;
  cfg.real_time = false;
  cfg.stop_at_end = true;
  cfg.true_table = true;  // the oracle variant hands out the simulator's table pose
  SimSource src(small_scenario(3), cfg);
  const sim::Simulator ref(small_scenario(3));
  SensorFrame f;
  for (int round = 0; round < 2; ++round) {
    for (int k = 0; k < 3; ++k) {
      ASSERT_TRUE(src.next(f)) << "round " << round << " frame " << k;
      const BopFrame want = ref.frame(k);
      EXPECT_EQ(f.index, k);
      EXPECT_DOUBLE_EQ(f.timestamp_s, want.timestamp_s);
      // The simulator is deterministic: identical bytes, not just close.
      EXPECT_TRUE(f.depth == want.depth);
      EXPECT_TRUE(f.color == want.rgb);
      EXPECT_TRUE(f.ir == want.ir);
      ASSERT_TRUE(f.T_table_camera);
      EXPECT_TRUE(f.T_table_camera->isApprox(ref.T_table_camera()));
    }
    EXPECT_FALSE(src.next(f));
    EXPECT_EQ(src.status().state, SourceState::ended);
    EXPECT_NE(src.status().reason.find("toy_car"), std::string::npos) << src.status().reason;
    src.restart();
    EXPECT_EQ(src.status().state, SourceState::running);
  }
}

TEST(SimSource, KeepsRunningPastTheScenarioByDefault) {
  SimSourceConfig cfg;
  cfg.real_time = false;
  SimSource src(small_scenario(2), cfg);
  SensorFrame f;
  for (int k = 0; k < 4; ++k) {
    ASSERT_TRUE(src.next(f));
    EXPECT_FALSE(f.T_table_camera) << "frame " << k << ": by default a camera that does not know its table";
  }
  EXPECT_EQ(f.index, 3);
  EXPECT_DOUBLE_EQ(f.timestamp_s, 3 / 30.0);
}

TEST(SimSource, RealTimePacingTakesTheFramesTime) {
  SimSource src(small_scenario(4));  // 30 fps, real time
  SensorFrame f;
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < 4; ++k) ASSERT_TRUE(src.next(f));
  // Frame 3 is due 0.1 s after frame 0: the source cannot have delivered it earlier.
  EXPECT_GE(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 0.099);
}

TEST(SimSource, OverriddenObjectAndHandAreWhereTheyWereSet) {
  SimSourceConfig cfg;
  cfg.real_time = false;
  SimSource src(small_scenario(5), cfg);
  const size_t car = src.object_index("car");
  const Pose T = planar_pose(0.2f, -0.1f, 0, 0.7f);
  src.set_object_pose(car, T);
  src.set_hand_pose(src.hand_index("right"), std::nullopt);
  SensorFrame f;
  ASSERT_TRUE(src.next(f));
  const BopFrame truth = src.last_frame_truth();
  const Pose T_table_camera = src.simulator().T_table_camera();
  EXPECT_TRUE((T_table_camera * truth.gt[car].T_camera_object).isApprox(T, 1e-5f));
  // The depth differs from the scenario's own frame 0 where the car was and where it is now.
  const BopFrame plain = src.simulator().frame(0);
  EXPECT_FALSE(f.depth == plain.depth);
  // The scenario's own state from a second simulator with the same overrides agrees exactly.
  BopFrame again;
  src.simulator().frame(0, src.overrides(), again);
  EXPECT_TRUE(again.depth == f.depth);
  src.clear_overrides();
  EXPECT_TRUE(src.overrides().empty());
  EXPECT_THROW(src.object_index("bicycle"), InputError);
  try {
    src.hand_index("third");
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("right"), std::string::npos) << "lists the hands there are: " << e.what();
  }
}

TEST(ReplaySource, FramesAreTheRecordingsAndEndAndRestart) {
  const fs::path dir = record("replay", 3);
  ReplaySourceConfig cfg;
  cfg.real_time = false;
  ReplaySource src(dir, cfg);
  const BopScene scene = BopScene::open(dir);
  SensorFrame f;
  for (int round = 0; round < 2; ++round) {
    for (size_t k = 0; k < 3; ++k) {
      ASSERT_TRUE(src.next(f));
      const BopFrame want = scene.read_frame(k);
      EXPECT_EQ(f.index, static_cast<std::int64_t>(k));
      EXPECT_TRUE(f.depth == want.depth);
      EXPECT_TRUE(f.color == want.rgb);
      EXPECT_NEAR(f.timestamp_s, want.timestamp_s - scene.read_frame(0).timestamp_s, 1e-9);
      ASSERT_TRUE(f.T_table_camera);  // the simulator's recording names its table
      EXPECT_TRUE(f.T_table_camera->isApprox(scene.info().T_camera_table.inverse(), 1e-5f));
    }
    EXPECT_FALSE(src.next(f));
    EXPECT_EQ(src.status().state, SourceState::ended);
    EXPECT_NE(src.status().reason.find("ended"), std::string::npos);
    src.restart();
  }
  fs::remove_all(dir);
}

TEST(ReplaySource, LoopStartsOver) {
  const fs::path dir = record("loop", 2);
  ReplaySourceConfig cfg;
  cfg.real_time = false;
  cfg.loop = true;
  ReplaySource src(dir, cfg);
  SensorFrame f;
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(src.next(f));
  EXPECT_EQ(f.index, 0);  // frames 0 1 0 1 0
  fs::remove_all(dir);
}

TEST(ReplaySource, DamagedFramesNameTheFileAndTheSourceGoesOn) {
  const fs::path dir = record("damaged", 4);
  ReplaySourceConfig cfg;
  cfg.real_time = false;
  ReplaySource src(dir, cfg);
  // After opening: frame 1's depth PNG disappears, frame 2's is cut short.
  fs::remove(depth_file(dir, 1));
  {
    std::ifstream in(depth_file(dir, 2), std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::ofstream out(depth_file(dir, 2), std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 3));
  }
  SensorFrame f;
  ASSERT_TRUE(src.next(f));
  EXPECT_EQ(f.index, 0);
  for (int bad : {1, 2}) {
    try {
      src.next(f);
      ADD_FAILURE() << "frame " << bad << " should not read";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(depth_file(dir, bad)), std::string::npos) << e.what();
    }
    EXPECT_EQ(src.status().state, SourceState::running);
    EXPECT_NE(src.status().last_error.find(depth_file(dir, bad)), std::string::npos);
  }
  EXPECT_EQ(f.index, 0);  // untouched by the failures
  ASSERT_TRUE(src.next(f));
  EXPECT_EQ(f.index, 3);
  EXPECT_EQ(src.status().bad_frames, 2);
  EXPECT_EQ(src.status().frames, 2);
  // Opening a recording that misses a file names it.
  try {
    ReplaySource again(dir, cfg);
    ADD_FAILURE() << "a recording without frame 1's depth opened";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("000001.png"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(MakeSource, KindsAndErrors) {
  SourceOptions opt;
  opt.real_time = false;
  auto s = make_source("sim:toy_car", opt);
  EXPECT_EQ(s->describe(), "sim:toy_car");
  EXPECT_DOUBLE_EQ(s->frame_rate_hz(), 30);
  EXPECT_THROW(make_source("camera:0", opt), InputError);
  EXPECT_THROW(make_source("sim:", opt), InputError);
  EXPECT_THROW(make_source("replay:/nonexistent/flowput", opt), InputError);
}

#ifdef FLOWPUT_HAVE_OPENNI2
TEST(OpenNI2Source, NoDeviceIsAFailureNamingTheUri) {
  for (const std::string uri : {"/nonexistent/recording.oni", "usb-does-not-exist"}) {
    OpenNI2Source src(uri);
    const SourceStatus st = src.status();
    EXPECT_EQ(st.state, SourceState::failed);
    EXPECT_NE(st.reason.find(uri), std::string::npos) << st.reason;
    SensorFrame f;
    EXPECT_FALSE(src.next(f));
    try {
      src.restart();
      ADD_FAILURE() << "restart of an absent device succeeded";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(uri), std::string::npos) << e.what();
    }
  }
}
#else
TEST(OpenNI2Source, NotInThisBuild) {
  EXPECT_THROW(make_source("openni2:any"), InputError);
}
#endif
