# Applications over FlowPut's per-frame results (§6): the relief-map photo browser and the car
# configurator as plain classes, and the closed loop that runs them on the simulated table.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
flowput_module(apps SOURCES ${sources}
  PUBLIC_DEPS flowput::core flowput::sim flowput::perception flowput::touch flowput::surface flowput::layout flowput::render
  PRIVATE_DEPS opencv_core opencv_imgproc nlohmann_json::nlohmann_json Threads::Threads)
