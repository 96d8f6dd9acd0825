#pragma once
// Recognition in a single frame (a captured cloud or one depth image), with every sensor-dependent
// threshold derived from the frame itself (sensor_scale.hpp): the table (or floor) plane is
// fitted to the frame, the noise σ_z is the plane fit's residual (or given), the pixel size is
// the median depth over the focal length. Then preprocess (§4.1.2–4.1.3) and recognize (§4.2) on
// every cluster that does not touch the image border. This is `flowput recognize`.
//
// Usage: setup = prepare_scene(frame); build the ModelDatabase with setup.top_view; then
// recognize_scene(frame, setup, db).
//
// Frames: the CloudFrame in the camera frame; poses in the table frame (T_table_object) and the
// camera frame (T_camera_object = T_camera_table · T_table_object). Metres. Pure functions.
#include <optional>
#include <string>
#include <vector>

#include "perception/cloud_frame.hpp"
#include "perception/preprocess.hpp"
#include "perception/recognition.hpp"
#include "perception/sensor_scale.hpp"
#include "perception/table_plane.hpp"

namespace flowput::perception {

struct SceneSetupConfig {
  TablePlaneConfig table;                  // inlier_band is widened to 4.5 σ_z once σ_z is known
  std::optional<Pose> T_camera_table;      // known plane (a calibrated scene): no fit
  std::optional<float> noise_sigma_m;      // known σ_z; else the plane fit's RMS residual (with a
                                           //   given plane and no σ_z: the Kinect v2 reference's)
  PreprocessConfig preprocess;             // the bases the scaled configs start from
  RecognitionConfig recognition;
  TopViewConfig top_view;
  // After the planar recognition (x, y, yaw with the model's base on the plane), refine all six
  // degrees of freedom by point-to-plane ICP on the cluster: a scanned model's lowest point is
  // rarely exactly its base, and a real floor or object is rarely exactly level.
  bool refine_6dof = true;
  int refine_points = 2000;                // cluster points used (evenly strided)
};

struct SceneSetup {
  bool ok = false;
  std::string reason;                      // why not (no plane)
  TablePlaneFit plane;                     // the fit (empty when T_camera_table was given)
  Pose T_camera_table = Pose::Identity();
  SensorScale scale;
  PreprocessConfig preprocess;             // scaled
  RecognitionConfig recognition;           // scaled
  TopViewConfig top_view;                  // scaled: give it to the ModelDatabase
  bool refine_6dof = true;
  int refine_points = 2000;
};

SceneSetup prepare_scene(const CloudFrame& frame, const SceneSetupConfig& cfg = {});

struct SceneObject {
  RecognitionResult recognition;           // found or not, with the reason
  Pose T_camera_object = Pose::Identity(); // when found: T_camera_table · recognition.T_table_object
  IcpResult refined;                       // the 6-DoF refinement (when refine_6dof); its pose is the one reported
  int cluster = -1;                        // index into SceneRecognition::pre.clusters
};

struct SceneRecognition {
  PreprocessResult pre;
  std::vector<SceneObject> clusters;       // one per cluster off the border, found or not
  double preprocess_ms = 0, recognition_ms = 0;
};

SceneRecognition recognize_scene(const CloudFrame& frame, const SceneSetup& setup, const ModelDatabase& db);

}  // namespace flowput::perception
