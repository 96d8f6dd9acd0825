// A projector calibration made for another camera than the frames': the Runtime keeps serving
// the frames and says so in its status, naming both cameras (core/camera_check.hpp).
#include <gtest/gtest.h>

#include "core/camera_check.hpp"
#include "flowput/v1/status.pb.h"
#include "server/proto_convert.hpp"
#include "sensor/sim_source.hpp"
#include "server/runtime.hpp"
#include "sim/scenario.hpp"
#include "test_wait.hpp"

namespace {

using namespace flowput;
using flowput::test::eventually;

std::unique_ptr<sensor::SimSource> relief_source() {
  sensor::SimSourceConfig c;
  c.real_time = false;
  return std::make_unique<sensor::SimSource>(sim::load_scenario(sim::resolve_scenario("relief_map")), c);
}

TEST(CalibratedCamera, TheSameCameraIsNoDifference) {
  const CameraModel cam = CameraModel::from_fov(512, 424, 1.22);
  CameraModel refined = cam;
  refined.fx *= 1.01, refined.cx += 2;  // a calibration's refinement of the factory's intrinsics
  EXPECT_EQ(camera_difference(cam, refined), "");
  CameraModel wider = cam;
  wider.width = 640;
  EXPECT_EQ(camera_difference(wider, cam), "a 640x424 camera, the frames are 512x424");
  CameraModel other_lens = cam;
  other_lens.fx *= 1.2;  // another unit or depth mode: beyond the 5 % a refinement moves
  EXPECT_NE(camera_difference(other_lens, cam).find("fx"), std::string::npos);
}

TEST(CalibratedCamera, FramesOfAnotherCameraAreServedAndTheStatusSaysSo) {
  for (const int width : {512, 640}) {
    auto src = relief_source();
    CameraModel calibrated = src->simulator().depth_camera();
    calibrated.width = width;
    server::ServerConfig cfg;
    cfg.lockstep = true;
    cfg.calibrated_camera = calibrated;
    cfg.calibration_name = "calib.yaml";
    server::Runtime rt(std::move(src), cfg);
    rt.start();
    ASSERT_TRUE(eventually([&] { return rt.status().frames_processed > 5; }, 60)) << "frames are processed either way";
    const server::RuntimeStatus st = rt.status();
    const std::string error = st.calibration_error;
    rt.stop();
    v1::GetStatusResponse served;  // what GetStatus answers
    server::to_proto(st, served);
    EXPECT_EQ(served.calibration_error(), error);
    if (width == 512) {
      EXPECT_EQ(error, "") << "the calibrated camera itself";
    } else {
      EXPECT_NE(error.find("calib.yaml is for a 640x424 camera, the frames are 512x424"), std::string::npos) << error;
    }
  }
}

}  // namespace
