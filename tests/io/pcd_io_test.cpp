#include "io/pcd_io.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/error.hpp"

namespace flowput {
namespace {

const std::filesystem::path kData = FLOWPUT_SHARED_DATA_DIR;

#define REQUIRE_SHARED_DATA(sub)                                                                 \
  if (!std::filesystem::exists(kData / sub))                                                     \
  GTEST_SKIP() << "real data not present at " << (kData / sub) << " (shared/data is absent)"

TEST(PcdRealData, ReadsTheOrganisedMugSceneWithColour) {
  REQUIRE_SHARED_DATA("pcl_mug");
  const PointSet s = load_pcd((kData / "pcl_mug/table_scene_mug_stereo_textured.pcd").string());
  EXPECT_EQ(s.width, 640);
  EXPECT_EQ(s.height, 480);
  EXPECT_TRUE(s.organized());
  EXPECT_EQ(s.colors.size(), s.size());
  // The data README: keeping z in (0, 1.5) m leaves 139,897 points.
  size_t kept = 0;
  for (const auto& p : s.points) kept += p.allFinite() && p.z() > 0 && p.z() < 1.5f;
  EXPECT_EQ(kept, 139897u);
}

TEST(PcdRealData, ReadsPerPointLabelsOfMosd) {
  REQUIRE_SHARED_DATA("mosd");
  const PointSet s = load_pcd((kData / "mosd/test18.pcd").string());
  ASSERT_EQ(s.labels.size(), s.size());
  EXPECT_TRUE(s.organized());
  // Labels follow the README: 0 invalid, 1-9 table, 20+ objects; every kind is present.
  size_t table = 0, object = 0;
  for (auto l : s.labels) {
    table += l >= 1 && l <= 9;
    object += l >= 20;
  }
  EXPECT_GT(table, 10000u);
  EXPECT_GT(object, 1000u);
}

TEST(PcdRealData, ReadsAnUnorganisedCloud) {
  REQUIRE_SHARED_DATA("models");
  const PointSet s = load_pcd((kData / "models/pcl_bunny_397pts.pcd").string());
  EXPECT_EQ(s.size(), 397u);
  EXPECT_FALSE(s.organized());
  EXPECT_EQ(count_finite(s), 397u);
}

TEST(Pcd, MissingAndTruncatedFilesNameTheFile) {
  EXPECT_THROW(load_pcd("/nonexistent/cloud.pcd"), InputError);
  const auto tmp = std::filesystem::temp_directory_path() / "flowput_truncated.pcd";
  {
    std::ofstream f(tmp);
    f << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 10\nHEIGHT 1\n"
         "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 10\nDATA ascii\n1 2 3\n4 5 6\n";
  }
  try {
    load_pcd(tmp.string());
    FAIL() << "a PCD file with 2 of 10 points must not load";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(tmp.string()), std::string::npos) << e.what();
  }
  std::filesystem::remove(tmp);
}

// PCL 1.13 reads header lines on past DATA while a line starts with a key: a COUNT line in the
// data removed every field and crashed it (fuzz_pcd's finding asked for 100 TB), and a comment in
// ascii data is read as a point (the last one lost). load_pcd refuses such a file naming it and
// the line; empty lines there, which PCL skips, still load.
TEST(Pcd, AHeaderKeyOrCommentInTheDataIsRefused) {
  const std::string header =
      "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n";
  const auto tmp = std::filesystem::temp_directory_path() / "flowput_key_after_data.pcd";
  for (const std::string line : {"COUNT 0 0 0", "COLUMNS0.5 -0.1 F F F", "\nSIZE 8 8 8", "# a comment"}) {
    SCOPED_TRACE(line);
    std::ofstream(tmp) << header << line << "\n1 2 3\n4 5 6\n";
    try {
      load_pcd(tmp.string());
      ADD_FAILURE() << "a header line or a comment in the data must not load";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(tmp.string()), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("PCD data line"), std::string::npos) << e.what();
    }
  }
  std::ofstream(tmp) << header << "\n1 2 3\n4 5 6\n";
  const PointSet s = load_pcd(tmp.string());
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s.points[0], Eigen::Vector3f(1, 2, 3));
  EXPECT_EQ(s.points[1], Eigen::Vector3f(4, 5, 6));
  std::filesystem::remove(tmp);
}

}  // namespace
}  // namespace flowput
