#include <gtest/gtest.h>

#include <utility>

#include "core/image.hpp"

namespace flowput {
namespace {

// A moved-from image used to keep its width and height with no pixels behind them, so
// contains() said yes and at() read freed memory. It must be empty and 0 × 0.
TEST(Image, MovedFromImageIsEmptyAndHasNoSize) {
  DepthImage a(4, 3, 1.5f);
  DepthImage b(std::move(a));
  EXPECT_EQ(b.width, 4);
  EXPECT_EQ(b.height, 3);
  ASSERT_EQ(b.size(), 12u);
  EXPECT_FLOAT_EQ(b.at(3, 2), 1.5f);
  EXPECT_EQ(a.width, 0);  // NOLINT(bugprone-use-after-move): the moved-from state is the test
  EXPECT_EQ(a.height, 0);
  EXPECT_TRUE(a.empty());
  EXPECT_FALSE(a.contains(0, 0));

  DepthImage c(2, 2, 0.f);
  c = std::move(b);
  EXPECT_EQ(c.width, 4);
  EXPECT_EQ(c.size(), 12u);
  EXPECT_EQ(b.width, 0);  // NOLINT(bugprone-use-after-move)
  EXPECT_FALSE(b.contains(0, 0));

  DepthImage& same = c;
  c = std::move(same);  // self-move keeps the image
  EXPECT_EQ(c.width, 4);
  EXPECT_EQ(c.size(), 12u);
}

TEST(Image, CopyKeepsBothAndComparesEqual) {
  ColorImage a(3, 2, Rgb8{1, 2, 3});
  ColorImage b = a;
  EXPECT_EQ(a, b);
  b.at(0, 0).r = 9;
  EXPECT_NE(a, b);
  EXPECT_EQ(a.at(0, 0).r, 1);
}

}  // namespace
}  // namespace flowput
