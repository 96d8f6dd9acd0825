// FaultSource against the simulator it wraps: the frames it delivers are exactly the simulator's
// frames that the plan neither drops nor loses, in order with their own timestamps; lost frames
// throw SourceLost (an InputError, so the server's bad-frame path survives them) naming the frame;
// the source comes back after the range; restart() replays the same plan; an ending inner source
// ends it.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <stdexcept>

#include "sensor/fault_source.hpp"
#include "sensor/sim_source.hpp"

using namespace flowput;
using namespace flowput::sensor;

namespace {

sim::Scenario small_scenario(int frames) {
  return sim::load_scenario(sim::resolve_scenario("toy_car"), {"frames=" + std::to_string(frames)});
}

std::unique_ptr<FrameSource> sim_source(int frames, bool stop_at_end) {
  SimSourceConfig cfg;
  cfg.real_time = false;
  cfg.stop_at_end = stop_at_end;
  cfg.ir = false;
  return std::make_unique<SimSource>(small_scenario(frames), cfg);
}

// Pulls `camera_frames` camera frames' worth through `src`: the simulator frame numbers delivered
// (found by matching the depth bytes against the reference) and the frame numbers lost.
struct Pulled {
  std::vector<int> delivered;
  std::vector<std::int64_t> index;
  std::set<int> lost;
};

Pulled pull(FaultSource& src, const sim::Simulator& ref, int camera_frames) {
  Pulled p;
  SensorFrame f;
  while (src.camera_frames() < camera_frames) {
    const auto before = src.camera_frames();
    try {
      if (!src.next(f)) break;
    } catch (const SourceLost& e) {
      const int k = static_cast<int>(src.camera_frames() - 1);
      EXPECT_GE(k, before) << "dropped frames before a lost one are taken in the same call";
      EXPECT_NE(std::string(e.what()).find("frame " + std::to_string(k)), std::string::npos) << e.what();
      EXPECT_EQ(e.where(), src.describe());
      p.lost.insert(k);
      continue;
    }
    // The delivered frame is the last one taken; its timestamp and bytes say which simulator frame.
    const int k = static_cast<int>(src.camera_frames() - 1);
    const BopFrame want = ref.frame(k);
    EXPECT_DOUBLE_EQ(f.timestamp_s, want.timestamp_s) << "camera frame " << k;
    EXPECT_TRUE(f.depth == want.depth) << "camera frame " << k << ": not the simulator's frame";
    p.delivered.push_back(k);
    p.index.push_back(f.index);
  }
  return p;
}

}  // namespace

TEST(FaultSource, DeliversExactlyTheFramesThePlanKeepsAndLosesTheRest) {
  // Two lost ranges (one a single frame), drops inside, next to and outside them; frame 0 dropped.
  const FaultPlan plan{{{3, 5}, {9, 9}}, {0, 2, 6, 11}};
  const int n = 14;
  FaultSource src(sim_source(n, false), plan);
  const sim::Simulator ref(small_scenario(n));
  for (int round = 0; round < 2; ++round) {
    const Pulled p = pull(src, ref, n);
    EXPECT_EQ(p.delivered, (std::vector<int>{1, 7, 8, 10, 12, 13})) << "round " << round;
    EXPECT_EQ(p.lost, (std::set<int>{3, 4, 5, 9})) << "round " << round;
    // index counts delivered frames from 0 (the FrameSource contract), whatever was dropped.
    for (size_t i = 0; i < p.index.size(); ++i) EXPECT_EQ(p.index[i], static_cast<std::int64_t>(i));
    const SourceStatus st = src.status();
    EXPECT_EQ(st.state, SourceState::running) << "a lost camera is expected back";
    EXPECT_EQ(st.frames, 6);
    EXPECT_EQ(st.bad_frames, 4);
    EXPECT_NE(st.last_error.find("frame 9"), std::string::npos) << st.last_error;
    src.restart();  // the plan starts over with the inner source
    EXPECT_EQ(src.camera_frames(), 0);
    EXPECT_EQ(src.status().frames, 0);
  }
}

TEST(FaultSource, SourceLostIsAnInputErrorSoTheBadFramePathSurvivesIt) {
  FaultSource src(sim_source(3, false), FaultPlan{{{0, 0}}, {}});
  SensorFrame f;
  EXPECT_THROW(src.next(f), InputError);
  ASSERT_TRUE(src.next(f));
  EXPECT_EQ(f.index, 0);
  EXPECT_DOUBLE_EQ(f.timestamp_s, sim::Simulator(small_scenario(3)).frame(1).timestamp_s);
}

TEST(FaultSource, EmptyPlanIsTheInnerSource) {
  const int n = 4;
  FaultSource src(sim_source(n, true), FaultPlan{});
  const sim::Simulator ref(small_scenario(n));
  const Pulled p = pull(src, ref, n + 2);
  EXPECT_EQ(p.delivered, (std::vector<int>{0, 1, 2, 3}));
  EXPECT_TRUE(p.lost.empty());
  EXPECT_EQ(src.status().state, SourceState::ended);
  EXPECT_EQ(src.camera_frames(), n) << "a false next() takes no camera frame";
}

TEST(FaultSource, DropsPastTheEndEndTheSource) {
  // The last two frames are dropped: the source ends rather than delivering anything else.
  FaultSource src(sim_source(4, true), FaultPlan{{}, {2, 3}});
  SensorFrame f;
  ASSERT_TRUE(src.next(f));
  ASSERT_TRUE(src.next(f));
  EXPECT_FALSE(src.next(f));
  EXPECT_EQ(src.status().state, SourceState::ended);
  EXPECT_EQ(src.status().frames, 2);
}

TEST(FaultSource, BadPlansAreRefused) {
  EXPECT_THROW(FaultSource(sim_source(2, false), FaultPlan{{{4, 3}}, {}}), std::invalid_argument);
  EXPECT_THROW(FaultSource(sim_source(2, false), FaultPlan{{{-1, 3}}, {}}), std::invalid_argument);
  EXPECT_THROW(FaultSource(sim_source(2, false), FaultPlan{{}, {-2}}), std::invalid_argument);
  EXPECT_THROW(FaultSource(nullptr, FaultPlan{}), std::invalid_argument);
}

TEST(FaultSource, CoveredFramesHaveNoDepthAndTheOthersAreUntouched) {
  const int n = 6;
  FaultSource src(sim_source(n, false), FaultPlan{}, {{2, 3}});
  const sim::Simulator ref(small_scenario(n));
  SensorFrame f;
  for (int k = 0; k < n; ++k) {
    ASSERT_TRUE(src.next(f));
    const BopFrame want = ref.frame(k);
    if (k == 2 || k == 3) {
      EXPECT_TRUE(std::all_of(f.depth.data.begin(), f.depth.data.end(), [](float z) { return z == 0; })) << "frame " << k;
      EXPECT_TRUE(std::all_of(f.color.data.begin(), f.color.data.end(), [](const Rgb8& c) { return c.r < 10 && c.g < 10 && c.b < 10; }));
      EXPECT_EQ(f.depth.width, want.depth.width) << "a covered frame keeps its size";
    } else {
      EXPECT_TRUE(f.depth == want.depth) << "frame " << k;
      EXPECT_TRUE(f.color == want.rgb) << "frame " << k;
    }
  }
  EXPECT_THROW(FaultSource(sim_source(2, false), FaultPlan{}, {{3, 1}}), std::invalid_argument);
}

TEST(FaultSource, UnpairedFramesHaveDepthButNoColourOrIr) {
  const int n = 6;
  SimSourceConfig cfg;
  cfg.real_time = false;  // IR on, as the simulator delivers it by default
  FaultSource src(std::make_unique<SimSource>(small_scenario(n), cfg), FaultPlan{}, {}, {{1, 1}, {4, 5}});
  const sim::Simulator ref(small_scenario(n));
  SensorFrame f;
  for (int k = 0; k < n; ++k) {
    ASSERT_TRUE(src.next(f));
    const BopFrame want = ref.frame(k);
    EXPECT_TRUE(f.depth == want.depth) << "frame " << k << ": depth is always delivered";
    const bool unpaired = k == 1 || k >= 4;
    EXPECT_EQ(f.color.empty(), unpaired) << "frame " << k;
    EXPECT_EQ(f.ir.empty(), unpaired) << "frame " << k;
    if (!unpaired) {
      EXPECT_TRUE(f.ir == want.ir) << "frame " << k;
    }
  }
  EXPECT_THROW(FaultSource(sim_source(2, false), FaultPlan{}, {}, {{2, 1}}), std::invalid_argument);
}
