#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/error.hpp"
#include "io/cloud_io.hpp"

namespace flowput {
namespace {

std::string write_file(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() / name;
  std::ofstream(p, std::ios::binary) << text;
  return p.string();
}

TEST(CloudIo, AsciiPlyWithNormalsInMillimetres) {
  const std::string f = write_file("flowput_cloud_ascii.ply",
                                   "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
                                   "property float nx\nproperty float ny\nproperty float nz\nend_header\n1 2 3 0 0 2\n4 5 6 1 0 0\n");
  const PlyCloud c = load_ply_cloud(f, LengthUnit::mm);
  ASSERT_EQ(c.points.size(), 2u);
  EXPECT_EQ(c.faces, 0u);
  EXPECT_NEAR((c.points.points[1] - Eigen::Vector3f(0.004f, 0.005f, 0.006f)).norm(), 0, 1e-7f);
  ASSERT_TRUE(c.points.has_normals());
  EXPECT_NEAR((c.points.normals[0] - Eigen::Vector3f::UnitZ()).norm(), 0, 1e-7f);  // normalised
}

TEST(CloudIo, BinaryPlyWithFacesCountsThem) {
  std::string body = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                     "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const float v[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  body.append(reinterpret_cast<const char*>(v), sizeof v);
  const unsigned char n = 3;
  const int idx[3] = {0, 1, 2};
  body.push_back(static_cast<char>(n));
  body.append(reinterpret_cast<const char*>(idx), sizeof idx);
  const PlyCloud c = load_ply_cloud(write_file("flowput_cloud_bin.ply", body));
  EXPECT_EQ(c.points.size(), 3u);
  EXPECT_EQ(c.faces, 1u);
  EXPECT_FALSE(c.points.has_normals());
  EXPECT_FLOAT_EQ(c.points.points[1].x(), 1.0f);
}

TEST(CloudIo, BadFilesAreInputErrorsNamingTheFile) {
  EXPECT_THROW(load_ply_cloud("/nonexistent/x.ply"), InputError);
  const std::string trunc = write_file("flowput_cloud_trunc.ply",
                                       "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n");
  try {
    load_ply_cloud(trunc);
    FAIL() << "a truncated file was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), trunc);
  }
  EXPECT_THROW(load_ply_cloud(write_file("flowput_cloud_noxyz.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float a\nend_header\n1\n")),
               InputError);
  EXPECT_THROW(load_ply_cloud(write_file("flowput_cloud_magic.ply", "not a ply\n")), InputError);
}

}  // namespace
}  // namespace flowput
