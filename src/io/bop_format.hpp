#pragma once
// The BOP scene folder format and its records in memory (bop_scene_writer.hpp writes it,
// bop_scene_reader.hpp reads it; bop_scene.hpp includes both).
//
// One recording (a simulated run or a real camera) on disk as one BOP scene folder, so that both
// are read by the same code, and real BOP scenes (bop_toolkit's "BOP-scenewise" layout) can be
// read as well.
//
// Layout of a scene folder DIR (image files are %06d.png named by the image id):
//   depth/        16-bit depth PNG, value × depth_scale = mm                    (BOP)
//   rgb/          8-bit colour PNG (a real BOP scene may have .jpg)              (BOP)
//   ir/           16-bit IR PNG of the depth camera                              (FlowPut)
//   instances/    16-bit PNG of FlowPut instance ids per depth pixel, 0 = none   (FlowPut)
//   mask_hand/    8-bit PNG, non-zero where a hand is, per depth pixel           (FlowPut)
//   scene_camera.json   {"<id>": {cam_K[9] row-major, depth_scale (mm per unit),
//                                 cam_R_w2c[9] row-major, cam_t_w2c[3] mm,
//                                 flowput_timestamp_s}}                          (BOP + 1 key)
//   scene_gt.json       {"<id>": [{obj_id, cam_R_m2c[9] row-major, cam_t_m2c[3] mm,
//                                  flowput_instance_id}]}                         (BOP + 1 key)
//   scene_gt_info.json  {"<id>": [{bbox_obj[4] x y w h, bbox_visib[4], px_count_all,
//                                  px_count_valid, px_count_visib, visib_fract}]} (BOP)
//   flowput_touch_gt.json {"<id>": [{hand, finger, touching, distance_m, surface, instance_id,
//                                  triangle, region, point_table_m[3], point_object_m[3],
//                                  normal_table[3]}]}                             (FlowPut)
//   flowput_scene.json  BopSceneInfo (see below), metres                          (FlowPut)
// BOP stores millimetres; in memory everything is metres (converted here, at the edge).
// FlowPut's own files store metres, with the unit in the key name.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "core/pose.hpp"

namespace flowput {

// One annotated object instance in one frame (scene_gt.json).
struct BopObjectGt {
  int obj_id = 0;
  Pose T_camera_object = Pose::Identity();  // metres (BOP's cam_R_m2c, cam_t_m2c)
  int instance_id = 0;                      // FlowPut's stable instance id, 0 = none
};

// BOP's visibility statistics of one BopObjectGt (scene_gt_info.json), same order as the gt.
struct BopObjectInfo {
  std::array<int, 4> bbox_obj{-1, -1, -1, -1};    // x, y, width, height (pixels); -1 = none
  std::array<int, 4> bbox_visib{-1, -1, -1, -1};  // of the visible part
  int px_count_all = 0;    // pixels of the whole silhouette
  int px_count_valid = 0;  // of those, with valid depth
  int px_count_visib = 0;  // visible pixels
  float visib_fract = 0;   // px_count_visib / px_count_all
};

// Ground truth of one fingertip near a surface in one frame (flowput_touch_gt.json).
struct TouchContactGt {
  int hand = 0;
  int finger = 0;
  bool touching = false;     // false: hovering
  float distance = 0;        // fingertip surface to target surface, metres
  std::string surface;       // "table" or "object"
  int instance_id = 0;       // the touched object instance (surface == "object"), 0 = none
  int triangle = -1;         // the touched model triangle, -1 = none
  std::string region;        // the touch region's name, empty = none
  Eigen::Vector3f point_table = Eigen::Vector3f::Zero();   // contact point, table frame, metres
  Eigen::Vector3f point_object = Eigen::Vector3f::Zero();  // contact point, object frame, metres
  Eigen::Vector3f normal_table = Eigen::Vector3f::UnitZ(); // surface normal at it, table frame
};

// One frame. Every image is optional: an empty image is not written, and a stream absent on
// disk reads as an empty image. depth/, rgb/ and ir/ are all-or-nothing per scene (the writer
// checks); instances/ and mask_hand/ may be present for some frames only.
struct BopFrame {
  int image_id = 0;
  double timestamp_s = 0;  // BOP has no time; a BOP scene without it reads index / frame rate
  CameraModel camera;      // intrinsics of depth/ (and of rgb/ when there is no colour camera)
  Pose T_camera_world = Pose::Identity();  // BOP's cam_R_w2c, cam_t_w2c (metres)
  DepthImage depth;
  ColorImage rgb;
  IrImage ir;                   // depth camera pixels
  LabelImage instances;         // depth camera pixels, FlowPut instance ids, 0 = none
  Image<std::uint8_t> hand_mask;  // depth camera pixels, non-zero = hand
  std::vector<BopObjectGt> gt;
  std::vector<BopObjectInfo> gt_info;  // empty, or one per gt
  std::vector<TouchContactGt> contacts;
};

struct BopObjectModel {
  int obj_id = 0;
  std::string name;        // empty when unknown (a plain BOP scene)
  std::string model_file;  // relative to the scene folder, e.g. "models/obj_000001.ply"; may be empty
  bool symmetric = false;
};

// FlowPut's description of the whole scene (flowput_scene.json). A BOP scene without that file
// gets these defaults, its depth camera from the first frame and its objects from scene_gt.json
// (unnamed).
struct BopSceneInfo {
  static constexpr int kFormatVersion = 1;
  int format_version = kFormatVersion;
  std::string scenario;
  std::uint64_t seed = 0;
  double frame_rate_hz = 30;
  double depth_scale_mm = 1.0;  // millimetres per depth PNG unit (the writer uses it for every frame)
  // The depth camera's size and distortion (BOP's cam_K has neither), and its nominal
  // intrinsics. Left at width 0, the writer takes it from the first frame.
  CameraModel depth_camera;
  Pose T_camera_table = Pose::Identity();  // table frame: z up, z = 0 the table surface
  // Set when rgb/ comes from a separate colour camera rather than being registered to depth/.
  std::optional<CameraModel> color_camera;
  Pose T_depth_color = Pose::Identity();  // colour-camera points → depth-camera frame
  std::optional<CameraModel> projector;
  Pose T_table_projector = Pose::Identity();
  std::vector<BopObjectModel> objects;

  // nullptr when obj_id is not listed.
  const BopObjectModel* find_object(int obj_id) const {
    for (const BopObjectModel& o : objects)
      if (o.obj_id == obj_id) return &o;
    return nullptr;
  }
};

}  // namespace flowput
