#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/error.hpp"
#include "io/cloud_io.hpp"
#include "io/mesh_io.hpp"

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

// The message of the InputError `read` throws, "(accepted)" when it throws none.
template <typename F>
std::string input_error(F&& read) {
  try {
    read();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(accepted)";
}

// A list whose count is a float type is refused in the header (a NaN count was undefined in the
// cast to a size: fuzz_ply), and a negative count in a signed type where it is read.
TEST(CloudIo, ListCountsMustBeWholeNumbersAtLeastZero) {
  const std::string fl = write_file("flowput_cloud_floatcount.ply", "ply\nformat binary_little_endian 1.0\nelement face 1\n"
                                                                      "property list float int vertex_indices\nelement vertex 0\n"
                                                                      "property float x\nproperty float y\nproperty float z\nend_header\n");
  const std::string e1 = input_error([&] { load_ply_cloud(fl); });
  EXPECT_NE(e1.find("a list's count must be an integer type, not float"), std::string::npos) << e1;
  std::string neg = "ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list char int vertex_indices\nelement vertex 0\n"
                    "property float x\nproperty float y\nproperty float z\nend_header\n";
  neg += static_cast<char>(-3);
  const std::string e2 = input_error([&] { load_ply_cloud(write_file("flowput_cloud_negcount.ply", neg)); });
  EXPECT_NE(e2.find("a list of -3 items"), std::string::npos) << e2;
}

// An element with items but no properties is refused by both PLY readers: its items take no bytes,
// so a large count only spun (fuzz_ply: 766 million faces, the property line glued to the count).
TEST(CloudIo, ItemsWithoutPropertiesAreRefusedByBothReaders) {
  const std::string f = write_file("flowput_cloud_noprops.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                                                  "property float z\nelement face 00766349667property list uchar int vertex_indices\n"
                                                                  "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  const std::string e1 = input_error([&] { load_mesh(f, {LengthUnit::m}); });
  EXPECT_NE(e1.find("element 'face' has 766349667 items but no properties"), std::string::npos) << e1;
  const std::string g = write_file("flowput_cloud_noprops2.ply", "ply\nformat binary_little_endian 1.0\nelement face 1000000000000\n"
                                                                   "element vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n");
  const std::string e2 = input_error([&] { load_ply_cloud(g); });
  EXPECT_NE(e2.find("element 'face' has 1000000000000 items but no properties"), std::string::npos) << e2;
}

// An element count below zero is refused at its header line (read unsigned, "-2" was 2^64 - 2 and
// the skip of an element before the vertices went on past the file's end: fuzz_ply's time-out);
// a count beyond the file, before the vertices, ends at the file's end with the element named.
TEST(CloudIo, ElementCountsBelowZeroOrBeyondTheFileAreRefused) {
  for (const char* format : {"ascii", "binary_big_endian"}) {
    const std::string head = std::string("ply\nformat ") + format + " 1.0\n";
    const std::string neg = write_file("flowput_cloud_neg.ply", head + "element face -2\nproperty list uchar int vertex_indices\n"
                                                                        "element vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n");
    const std::string e1 = input_error([&] { load_ply_cloud(neg); });
    EXPECT_NE(e1.find("element face -2"), std::string::npos) << format << ": " << e1;
    const std::string many = write_file("flowput_cloud_many.ply", head + "element face 1000000000000000000\nproperty list uchar int vertex_indices\n"
                                                                         "element vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n3 0 0 0\n");
    const std::string e2 = input_error([&] { load_ply_cloud(many); });
    EXPECT_NE(e2.find("ends inside element 'face'"), std::string::npos) << format << ": " << e2;
  }
}

}  // namespace
}  // namespace flowput
