// Element messages → ElementSpec: what an application leaves unset.
#include <gtest/gtest.h>

#include "flowput/v1/elements.pb.h"
#include "server/scene_convert.hpp"
#include "server/scene_state.hpp"

namespace flowput::server {
namespace {

v1::Element table_element() {
  v1::Element e;
  e.set_element_id("photo");
  e.mutable_size()->set_x(0.08);
  e.mutable_size()->set_y(0.06);
  e.mutable_anchor()->mutable_table_point()->set_x(0.1);
  return e;
}

// proto3 reads an unset double as 0; an app that gives only max_distance must still get the
// default weights (1), or its element would ignore its anchor (seen in python/apps: 25 cm from
// its landmark at the table's edge).
TEST(SceneConvert, UnsetWeightsAreTheDefaults) {
  v1::Element e = table_element();
  e.mutable_constraints()->set_max_distance(0.25);
  const ElementSpec s = from_proto(e, SceneLimits{}, false);
  const ElementSpec defaults;
  EXPECT_DOUBLE_EQ(s.max_distance, 0.25);
  EXPECT_DOUBLE_EQ(s.w_distance, defaults.w_distance);
  EXPECT_DOUBLE_EQ(s.w_projectability, defaults.w_projectability);
  EXPECT_DOUBLE_EQ(s.w_facing, defaults.w_facing);
  EXPECT_DOUBLE_EQ(s.w_stability, defaults.w_stability);
  EXPECT_EQ(defaults.w_distance, 1);
}

TEST(SceneConvert, AnExplicitZeroWeightIsKept) {
  v1::Element e = table_element();
  e.mutable_constraints()->set_weight_facing(0);
  e.mutable_constraints()->set_weight_distance(2.5);
  const ElementSpec s = from_proto(e, SceneLimits{}, false);
  EXPECT_DOUBLE_EQ(s.w_facing, 0);
  EXPECT_DOUBLE_EQ(s.w_distance, 2.5);
  EXPECT_DOUBLE_EQ(s.w_projectability, 0);  // some weights given: the others are as given (0)
  // and back: to_proto states every weight, so a round trip is exact.
  v1::Element back;
  to_proto(s, back);
  const ElementSpec again = from_proto(back, SceneLimits{}, false);
  EXPECT_DOUBLE_EQ(again.w_facing, 0);
  EXPECT_DOUBLE_EQ(again.w_distance, 2.5);
}

}  // namespace
}  // namespace flowput::server
