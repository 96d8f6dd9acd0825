#include "calibration/calibration_file.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.hpp"

namespace flowput::calibration {
namespace {

Calibration sample() {
  Calibration c;
  c.camera.width = 512, c.camera.height = 424, c.camera.fx = 366.9, c.camera.fy = 364.8, c.camera.cx = 243, c.camera.cy = 207.7;
  c.camera.distortion = {0.0966, -0.283, 1.6e-4, -5e-4, 0.105};
  c.T_table_camera = look_at({0, -0.05f, 0.95f}, {0, 0, 0}, -Eigen::Vector3f::UnitY());
  c.table_plane_camera = transform(c.T_table_camera.inverse(), Plane{});
  c.projector.width = 1280, c.projector.height = 800, c.projector.fx = 2566.9, c.projector.fy = 2567.1, c.projector.cx = 639.5,
  c.projector.cy = 399.5;
  c.projector.distortion.k1 = 0.01;
  c.T_table_projector = look_at({0, -0.1f, 2.35f}, {0, 0, 0}, -Eigen::Vector3f::UnitY());
  c.quality.reprojection_median_px = 0.07;
  c.quality.coverage = 0.98;
  c.quality.views = 2;
  c.quality.source = "sim:calib_boxes sim:calib_boxes_2";
  return c;
}

std::string saved_text(const Calibration& c) {
  const auto file = std::filesystem::temp_directory_path() / "flowput_calib_roundtrip.yaml";
  save_calibration(file, c);
  std::ifstream f(file);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

TEST(CalibrationFile, RoundTrip) {
  const Calibration c = sample();
  const auto file = std::filesystem::temp_directory_path() / "flowput_calib_roundtrip.yaml";
  save_calibration(file, c);
  const Calibration r = load_calibration(file);
  // Written with 12 significant digits; poses are floats (7 digits).
  EXPECT_EQ(r.camera.width, 512);
  EXPECT_NEAR(r.camera.fx, c.camera.fx, 1e-9);
  EXPECT_NEAR(r.camera.distortion.k3, c.camera.distortion.k3, 1e-12);
  EXPECT_NEAR(r.projector.fy, c.projector.fy, 1e-9);
  EXPECT_NEAR(r.projector.distortion.k1, 0.01, 1e-12);
  EXPECT_TRUE(r.T_table_camera.isApprox(c.T_table_camera, 1e-6f));
  EXPECT_TRUE(r.T_table_projector.isApprox(c.T_table_projector, 1e-6f));
  EXPECT_TRUE(r.table_plane_camera.normal.isApprox(c.table_plane_camera.normal, 1e-6f));
  EXPECT_NEAR(r.table_plane_camera.d, c.table_plane_camera.d, 1e-6);
  EXPECT_EQ(r.quality.source, c.quality.source);
  EXPECT_EQ(r.quality.views, 2);
}

// A broken file gives an InputError naming the key (and the file:line).
void expect_error(const std::string& text, const std::string& key) {
  try {
    parse_calibration(text, "calib.yaml");
    FAIL() << "no error for a file with a problem in " << key;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    EXPECT_EQ(e.where().rfind("calib.yaml:", 0), 0u) << e.where();
  }
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto i = s.find(from);
  EXPECT_NE(i, std::string::npos) << from;
  return s.replace(i, from.size(), to);
}

TEST(CalibrationFile, BrokenFilesNameTheKey) {
  const std::string good = saved_text(sample());
  EXPECT_NO_THROW(parse_calibration(good, "calib.yaml"));
  expect_error(replace(good, "  fx: 2566.9\n", ""), "projector.fx");                      // missing
  expect_error(replace(good, "  fx: 2566.9\n", "  fx: -3\n"), "fx");                       // unusable
  expect_error(replace(good, "  fx: 2566.9\n", "  fx: wide\n"), "projector.fx");           // wrong type
  expect_error(replace(good, "  fx: 2566.9\n", "  fx: 2566.9\n  fov: 3\n"), "projector.fov");  // unknown
  expect_error(replace(good, "d_m:", "d_mm:"), "table_plane.d_m");
  expect_error(replace(good, "distortion: [0.0966", "distortion: [0.0966, 0"), "camera.distortion");
  expect_error(replace(good, "T_table_projector: [", "T_table_projector: [2, "), "projector.T_table_projector");
  expect_error(replace(good, "flowput_calibration: 1", "flowput_calibration: 9"), "flowput_calibration");
  EXPECT_THROW(load_calibration("/nonexistent/calib.yaml"), InputError);
}

}  // namespace
}  // namespace flowput::calibration
