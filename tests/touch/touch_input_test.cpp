// Bad input to the touch module: region files that name what the model does not have, configs
// with non-positive sizes or thresholds in the wrong order. Each is refused with the file, the
// key and the reason, and the regions in use stay as they were.
#include <gtest/gtest.h>

#include <string>

#include "core/error.hpp"
#include "touch/touch_contacts.hpp"
#include "touch/touch_regions.hpp"
#include "touch/touch_tracker.hpp"

namespace flowput::touch {
namespace {

// The message of the InputError `f` throws, "no error" when it throws none.
template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// A model with 12 triangles and 40 samples (the counts are all check_regions sees).
constexpr size_t kTriangles = 12, kSamples = 40;

TEST(TouchInput, ARegionFileNamingATriangleOrSampleTheModelLacksIsRefusedWithFileKeyAndReason) {
  const std::string bad_triangle = R"({"regions": [{"name": "roof", "triangles": [0, 11]}, {"name": "door", "triangles": [3, 12]}]})";
  const std::string e1 = error_of([&] { check_regions(parse_regions(bad_triangle, "car.regions.json"), kTriangles, kSamples, "car.regions.json"); });
  EXPECT_TRUE(has(e1, "car.regions.json: regions[1].triangles[1]")) << e1;  // the file, the key
  EXPECT_TRUE(has(e1, "triangle 12 does not exist (the model has 12 triangles)")) << e1;  // the reason
  const std::string bad_sample = R"({"regions": [{"name": "badge", "samples": [39, 40]}]})";
  const std::string e2 = error_of([&] { check_regions(parse_regions(bad_sample, "car.regions.json"), kTriangles, kSamples, "car.regions.json"); });
  EXPECT_TRUE(has(e2, "car.regions.json: regions[0].samples[1]")) << e2;
  EXPECT_TRUE(has(e2, "sample 40 does not exist (the model has 40 samples)")) << e2;
  // The last index that exists passes (the bound is exclusive, not off by one).
  EXPECT_EQ(error_of([&] {
              check_regions(parse_regions(R"({"regions": [{"name": "a", "triangles": [11], "samples": [39]}]})", "f"), kTriangles, kSamples, "f");
            }),
            "no error");
}

TEST(TouchInput, TheStoreKeepsItsPreviousRegionsWhenAFileIsRefused) {
  RegionStore store;
  const std::string good = R"({"regions": [{"name": "roof", "triangles": [0, 1]}, {"name": "tire", "samples": [5]}]})";
  store.load("car", good, "car.regions.json", kTriangles, kSamples);
  ASSERT_EQ(store.of("car").regions.size(), 2u);
  const std::vector<std::string> bad = {
      R"({"regions": [{"name": "roof", "triangles": [0, 99]}]})",  // a triangle the model lacks
      R"({"regions": [{"name": "roof", "samples": [400]}]})",      // a sample it lacks
      R"({"regions": [{"name": "roof", "spheres": [{"center": [0, 0, 0], "radius": 0}]}]})",  // a non-positive radius
      R"({"regions": [{"name": "roof"}]})",                          // an empty region
      "{not json",
  };
  for (const std::string& text : bad) {
    const std::string e = error_of([&] { store.load("car", text, "new.regions.json", kTriangles, kSamples); });
    EXPECT_TRUE(has(e, "new.regions.json")) << text << " -> " << e;
    // Nothing changed: the same two regions, naming the same places.
    ASSERT_EQ(store.of("car").regions.size(), 2u) << text;
    EXPECT_EQ(store.of("car").region_at(Eigen::Vector3f::Zero(), -1, 1), "roof") << text;
    EXPECT_EQ(store.of("car").region_at(Eigen::Vector3f::Zero(), 5, -1), "tire") << text;
  }
  // A good file replaces them; another model's regions are its own.
  store.load("car", R"({"regions": [{"name": "bonnet", "triangles": [7]}]})", "car2.regions.json", kTriangles, kSamples);
  EXPECT_EQ(store.of("car").region_at(Eigen::Vector3f::Zero(), -1, 7), "bonnet");
  EXPECT_EQ(store.of("car").region_at(Eigen::Vector3f::Zero(), -1, 1), "");
  EXPECT_TRUE(store.of("relief").regions.empty());
}

TEST(TouchInput, AContactConfigWithANonPositiveRadiusOrThresholdsOutOfOrderIsRefused) {
  EXPECT_EQ(error_of([] { check_config(ContactConfig{}, "touch.yaml: touch"); }), "no error");
  for (float r : {0.0f, -0.008f}) {
    ContactConfig c;
    c.fingertip_radius = r;
    const std::string e = error_of([&] { check_config(c, "touch.yaml: touch"); });
    EXPECT_TRUE(has(e, "touch.yaml: touch: fingertip_radius: must be a positive number of metres")) << e;
  }
  ContactConfig areas;
  areas.min_tip_area = 5e-4f;  // above the default max_tip_area (4e-4)
  const std::string ea = error_of([&] { check_config(areas, "touch.yaml: touch"); });
  EXPECT_TRUE(has(ea, "touch.yaml: touch: max_tip_area: must not be below min_tip_area")) << ea;
  ContactConfig sigma;
  sigma.sigma.samples = {{1.0f, 0.001f}, {0.5f, 0.002f}};
  EXPECT_TRUE(has(error_of([&] { check_config(sigma, "f"); }), "f: sigma[1]: ranges must increase"));
  ContactConfig capsule;
  capsule.capsule_radius = -0.001f;
  EXPECT_TRUE(has(error_of([&] { check_config(capsule, "f"); }), "f: capsule_radius"));
}

TEST(TouchInput, ATrackerConfigWithoutHysteresisOrWithNonPositiveValuesIsRefused) {
  EXPECT_EQ(error_of([] { check_config(TouchTrackerConfig{}, "f"); }), "no error");
  TouchTrackerConfig order;
  order.down_sigmas = 3.0f;
  order.up_sigmas = 2.0f;  // released at a clearance that starts a touch: no hysteresis
  const std::string e = error_of([&] { check_config(order, "server.yaml: touch"); });
  EXPECT_TRUE(has(e, "server.yaml: touch: up_sigmas: must not be below down_sigmas")) << e;
  TouchTrackerConfig gate;
  gate.match_distance = 0;
  EXPECT_TRUE(has(error_of([&] { check_config(gate, "f"); }), "f: match_distance: must be a positive number of metres"));
  TouchTrackerConfig frames;
  frames.frames_to_down = 0;
  EXPECT_TRUE(has(error_of([&] { check_config(frames, "f"); }), "f: frames_to_down"));
  TouchTrackerConfig unseen;
  unseen.frames_to_up_unseen = 0;
  EXPECT_TRUE(has(error_of([&] { check_config(unseen, "f"); }), "f: frames_to_up_unseen: must be at least 1 frame"));
  TouchTrackerConfig lift;
  lift.lift_radius = -0.01f;
  EXPECT_TRUE(has(error_of([&] { check_config(lift, "f"); }), "f: lift_radius: must be a positive number of metres"));
  // A server file's frames_to_up above the default frames_to_up_unseen is valid (the larger applies).
  TouchTrackerConfig slow_up;
  slow_up.frames_to_up = 6;
  EXPECT_EQ(error_of([&] { check_config(slow_up, "f"); }), "no error");
}

}  // namespace
}  // namespace flowput::touch
