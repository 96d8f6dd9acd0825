# calibration: the table plane and the camera <-> projector model (Gray codes decoded in the colour
# camera, lifted to 3D with the depth camera, projector intrinsics and pose solved from them).
# sim_capture.cpp is a separate target (flowput::calibration_sim): it drives the simulator's
# projector, and the calibration proper must not depend on the simulator.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER sources EXCLUDE REGEX ".*/sim_capture\\.cpp$")
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d imgcodecs structured_light)
# perception: the robust table-plane fit (RANSAC + least squares) and its moved-camera check are
# reused rather than copied.
flowput_module(calibration SOURCES ${sources}
  PUBLIC_DEPS flowput::core
  PRIVATE_DEPS flowput::perception opencv_core opencv_imgproc opencv_calib3d opencv_imgcodecs opencv_structured_light yaml-cpp)

flowput_module(calibration_sim SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/sim_capture.cpp
  PUBLIC_DEPS flowput::calibration flowput::sim
  PRIVATE_DEPS opencv_core)
