#include "calibration/sim_capture.hpp"

namespace flowput::calibration {

PatternCapture capture_sim(sim::Simulator& simulator, const std::vector<ColorImage>& patterns, int first_frame) {
  PatternCapture cap;
  cap.name = "sim:" + simulator.scenario().name;
  cap.camera = simulator.depth_camera();
  BopFrame f;
  for (size_t k = 0; k < patterns.size(); ++k) {
    simulator.set_projector_image(patterns[k]);
    simulator.frame(first_frame + static_cast<int>(k), f);
    cap.images.push_back(f.rgb);
    cap.depth.push_back(f.depth);
  }
  simulator.set_projector_image({});
  return cap;
}

}  // namespace flowput::calibration
