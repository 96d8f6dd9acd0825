#include "sim/scenario.hpp"

#include <gtest/gtest.h>

#include "core/error.hpp"

namespace flowput::sim {
namespace {

// Expects parse_scenario(text) to fail with a message that contains every one of `needles`.
void expect_error(const std::string& text, std::initializer_list<const char*> needles) {
  try {
    parse_scenario(text, "test.yaml");
    FAIL() << "expected an error for:\n" << text;
  } catch (const InputError& e) {
    for (const char* n : needles) EXPECT_NE(std::string(e.what()).find(n), std::string::npos) << e.what() << " lacks " << n;
  }
}

TEST(Scenario, EveryShippedScenarioLoads) {
  const auto names = shipped_scenarios();
  EXPECT_GE(names.size(), 6u);
  for (const auto& n : names) {
    const Scenario s = load_scenario(resolve_scenario(n));
    EXPECT_EQ(s.name, n);
    EXPECT_FALSE(s.description.empty()) << n;
    EXPECT_GT(s.frames, 0) << n;
  }
}

// projector.distortion: the lens the simulated projector's light leaves through (OpenCV's k1 k2
// p1 p2 k3; calibrate_test solves it back from the patterns); five values, each in (-1, 1).
TEST(Scenario, ProjectorDistortionIsReadAndChecked) {
  const Scenario s = parse_scenario("name: t\nprojector: {distortion: [0.08, -0.02, 0.001, 0, 0]}\n", "t.yaml");
  EXPECT_FLOAT_EQ(s.projector.distortion[0], 0.08f);
  EXPECT_FLOAT_EQ(s.projector.distortion[2], 0.001f);
  EXPECT_TRUE(parse_scenario("name: t\n", "t.yaml").projector.distortion.isZero()) << "a pinhole projector by default";
  expect_error("name: t\nprojector: {distortion: [1.5, 0, 0, 0, 0]}\n", {"test.yaml", "projector.distortion"});
  expect_error("name: t\nprojector: {distortion: [0.1, 0]}\n", {"test.yaml", "projector.distortion"});
}

TEST(Scenario, ReadsValuesAndKeepsDefaults) {
  const Scenario s = parse_scenario(
      "name: t\nframes: 12\nseed: 7\n"
      "objects:\n  - {name: a, model: box_5x5x2, pose: [0.1, 0.2, 90]}\n"
      "hands:\n  - {name: h, touches: [{target: a, top: [0, 0], start: 1.0, gap: 0.01}]}\n",
      "t.yaml");
  EXPECT_EQ(s.frames, 12);
  EXPECT_EQ(s.seed, 7u);
  ASSERT_EQ(s.objects.size(), 1u);
  EXPECT_FLOAT_EQ(s.objects[0].pose.z(), 90.0f);
  ASSERT_EQ(s.hands[0].touches.size(), 1u);
  EXPECT_FLOAT_EQ(s.hands[0].touches[0].gap, 0.01f);
  EXPECT_TRUE(s.hands[0].touches[0].ray_dir.isApprox(-Eigen::Vector3f::UnitZ()));
  // Defaults: the Kinect v2 95 cm above the table (§7), 30 fps.
  EXPECT_FLOAT_EQ(s.camera.position.z(), 0.95f);
  EXPECT_FLOAT_EQ(s.fps, 30.0f);
}

TEST(Scenario, UnknownKeysAreErrorsWithTheirLine) {
  expect_error("name: t\nframes: 3\nfrmes: 4\n", {"test.yaml:3", "frmes"});
  expect_error("name: t\nobjects:\n  - {name: a, model: box_5x5x2, colour: [1, 2, 3]}\n", {"test.yaml:3", "objects[0].colour"});
}

TEST(Scenario, WrongTypesAndRangesAreErrors) {
  expect_error("frames: many\n", {"test.yaml:1", "frames", "integer"});
  expect_error("frames: 0\n", {"frames"});
  expect_error("objects:\n  - {model: box_5x5x2, pose: [1, 2]}\n", {"test.yaml:2", "pose", "3 numbers"});
  expect_error("occluders:\n  - {object: x, share: 0.5}\n", {"no object named 'x'"});
  expect_error("objects:\n  - {name: a, model: box_5x5x2}\noccluders:\n  - {object: a, start: -1}\n", {"occluders[0].start", "seconds"});
  expect_error("objects:\n  - {name: a, model: box_5x5x2}\nhands:\n  - touches: [{target: b, top: [0, 0]}]\n", {"no object named 'b'"});
  expect_error("objects:\n  - {name: a, model: box_5x5x2}\n  - {name: a, model: box_5x5x2}\n", {"used twice"});
  expect_error("name: [unclosed\n", {"test.yaml", "YAML syntax error"});
  expect_error("", {"empty"});
  // Lifted paths: [x, y, height(, tilt_deg)]; never below the table, never on a sliding document.
  expect_error("objects:\n  - {name: a, model: box_5x5x2, path: {waypoints: [[0, 0, 0], [0, 0, -0.1]]}}\n", {"waypoints[1]", "height"});
  expect_error("objects:\n  - {name: a, model: box_5x5x2, path: {waypoints: [[0, 0, 0, 0], [0, 0, 0.1, 120]]}}\n", {"waypoints[1]", "tilt"});
  expect_error("objects:\n  - {name: a, model: box_5x5x2}\nhands:\n  - {carry: a, carry_start: 2, carry_end: 1}\n", {"carry_end"});
}

TEST(Scenario, OverridesChangeValuesBeforeReading) {
  const std::string text = "objects:\n  - {name: a, model: box_5x5x2, path: {preset: paper_215cm, speed: 0.1}}\n"
                           "occluders:\n  - {object: a, share: 0.5}\n";
  const Scenario s = parse_scenario(text, "t.yaml", ".", {"occluders[0].share=0.3", "objects[0].path.speed=0.25", "frames=5"});
  EXPECT_FLOAT_EQ(s.occluders[0].share, 0.3f);
  EXPECT_FLOAT_EQ(s.occluders[0].start, 0.0f);  // default: from the first frame
  EXPECT_FLOAT_EQ(s.objects[0].path->speed, 0.25f);
  EXPECT_EQ(s.frames, 5);
  EXPECT_THROW(parse_scenario(text, "t.yaml", ".", {"occluders[3].share=0.3"}), InputError);
  EXPECT_THROW(parse_scenario(text, "t.yaml", ".", {"noequals"}), InputError);
  // An override cannot smuggle in an unknown key either.
  EXPECT_THROW(parse_scenario(text, "t.yaml", ".", {"occluders[0].shar=0.3"}), InputError);
}

TEST(Scenario, MissingFileAndUnknownNameAreErrors) {
  EXPECT_THROW(load_scenario("/nonexistent/x.yaml"), InputError);
  try {
    resolve_scenario("no_such_scenario");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("relief_map"), std::string::npos) << "lists the shipped ones: " << e.what();
  }
}

}  // namespace
}  // namespace flowput::sim
