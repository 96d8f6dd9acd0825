#pragma once
// What the scene-reading subcommands (track, touches) share: --model arguments, the model
// database they make, and the table frame of a recorded scene.
#include <optional>
#include <string>
#include <vector>

#include "core/pose.hpp"
#include "io/bop_scene.hpp"
#include "perception/recognition.hpp"

namespace flowput::cli {

struct ModelArg {
  std::string name, file, unit = "m";
};

// NAME=FILE[:unit]; throws UsageError.
ModelArg parse_model_arg(const std::string& a);

// The given models, or without any the scene's own (models/, millimetres); throws UsageError when
// there are none. Several copies of one model share its entry.
perception::ModelDatabase load_models(std::vector<ModelArg> models, const BopScene& scene);

// T_camera_table from the scene when it has one, else fitted to the first frame.
Pose camera_table(const BopScene& scene);
// T_camera_table from the scene when it has one (flowput_scene.json's T_camera_table), else
// nullopt: the pipeline's table model finds the table in the frames.
std::optional<Pose> recorded_camera_table(const BopScene& scene);

}  // namespace flowput::cli
