# calibration: the table plane and the camera <-> projector model (Gray codes decoded in the colour
# camera, lifted to 3D with the depth camera, projector intrinsics and pose solved from them).
# sim_capture.cpp is a separate target (flowput::calibration_sim): it drives the simulator's
# projector, and the calibration proper must not depend on the simulator.
# The live loop (a camera and a projector window or the virtual hardware) is another target,
# flowput::calibration_live: it needs the sensor sources, the simulator and the window backend,
# and perception's table model (learned from the empty-table capture).
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
set(live_sources ${CMAKE_CURRENT_SOURCE_DIR}/live_calibration.cpp ${CMAKE_CURRENT_SOURCE_DIR}/virtual_rig.cpp
                 ${CMAKE_CURRENT_SOURCE_DIR}/window_display.cpp ${CMAKE_CURRENT_SOURCE_DIR}/empty_table.cpp)
list(FILTER sources EXCLUDE REGEX ".*/(sim_capture|live_calibration|virtual_rig|window_display|empty_table)\\.cpp$")
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d imgcodecs structured_light)
# perception: the robust table-plane fit (RANSAC + least squares) and its moved-camera check are
# reused rather than copied.
flowput_module(calibration SOURCES ${sources}
  PUBLIC_DEPS flowput::core
  PRIVATE_DEPS flowput::perception opencv_core opencv_imgproc opencv_calib3d opencv_imgcodecs opencv_structured_light yaml-cpp)

flowput_module(calibration_sim SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/sim_capture.cpp
  PUBLIC_DEPS flowput::calibration flowput::sim
  PRIVATE_DEPS opencv_core)

# flowput_sensor and flowput_render are defined later in src/CMakeLists.txt; targets are resolved
# when the build is generated.
find_package(OpenGL REQUIRED COMPONENTS OpenGL)
flowput_module(calibration_live SOURCES ${live_sources}
  PUBLIC_DEPS flowput_calibration flowput_sensor flowput_perception
  PRIVATE_DEPS flowput_render OpenGL::OpenGL opencv_core opencv_imgproc)
