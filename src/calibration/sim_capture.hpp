#pragma once
// Pattern captures from the simulator: the simulated projector shows each pattern in turn, the
// simulated colour camera (registered to the depth camera, seeing the projected light and its
// shadows) takes one frame per pattern, and the depth of every frame is kept for averaging.
// Frame i of the capture is simulator frame first_frame + i (its own noise); the scene must be
// static (objects without paths, no hands), as a real calibration's is.
//
// Part of the flowput::calibration_sim target: the calibration itself does not depend on sim.
// Not thread-safe (it sets the simulator's projector image).
#include <vector>

#include "calibration/correspondences.hpp"
#include "sim/simulator.hpp"

namespace flowput::calibration {

PatternCapture capture_sim(sim::Simulator& simulator, const std::vector<ColorImage>& patterns, int first_frame = 0);

}  // namespace flowput::calibration
