#pragma once
// Body edge pixels: pixels at a body cluster's rim that the isolated-point filter dropped, given
// back to the body.
//
// Seen from above, a fingertip's front and lower rim is a band one or two pixels wide over a
// steep depth step, at grazing incidence (the depth noise there is ~3× that at the cap's top).
// Its pixels have their in-row neighbours and little else within the filter's 7.5 mm (§4.1.2:
// 5 neighbours needed), so preprocess drops them as isolated — and with them the fingertip's
// lowest visible points, which is what touch detection measures a touch by (a fingertip resting
// on the relief map's peak showed 16-18 mm of clearance instead of its 8 mm radius in one frame
// out of three; touch_bench, TOUCH.md "Contact → down").
//
// attach_body_edges looks at the image neighbours (`rings` deep) of every body pixel: a pixel
// with valid depth above the table's height threshold that preprocess did not keep, whose point
// lies within `max_distance` (3D) of `min_body_neighbours` body pixels next to it (not an
// object's own, `object_point`), joins that body. The filter is
// right to drop isolated noise in the open; next to a body it removes the body's own rim. Only
// the bodies change: tracking and recognition see preprocess's clusters as they were.
//
// Frames: depth and rays in the camera frame, points in the table frame (z up, z = 0 the table
// top), metres. Pure function of its arguments (the scratch holds no state between calls).
#include <cstdint>
#include <functional>
#include <vector>

#include "core/image.hpp"
#include "core/pose.hpp"
#include "perception/preprocess.hpp"

namespace flowput::perception {

struct BodyEdgeConfig {
  int rings = 1;               // pixels: how far out from a body's pixels to look (image rings); 0 = off
  float max_distance = 0.01f;  // metres in 3D to the body pixels next to it (PreprocessConfig::connect_distance)
  // Body pixels among its 8 neighbours within max_distance. 2: a rim pixel has the two or three
  // of the row inside it; a flying pixel outside the silhouette (its depth mixed towards the
  // background) touches one — with 1, a finger hovering 10 mm over the block gained points 7 mm
  // above it and 3 of 12 such hovers became touches (touch_bench).
  int min_body_neighbours = 2;
  // Metres from a tracked object's posed model surface within which a body pixel counts as the
  // object's own (ObjectPointTest, as the pipeline builds it); 0: off (the default). Tried at
  // 5 mm against the rim pixels of a held box: it also refused the fingertip's own lowest rim
  // next to the contact (its neighbours there lie within 5 mm of the surface), and a convex touch
  // went down 3 frames late again; touch's max_tip_extent handles the held box instead.
  float object_band = 0.0f;
};

// Per-pixel work buffer (a byte a pixel). Pass the same one every frame.
struct BodyEdgeScratch {
  std::vector<std::uint8_t> state;
  std::vector<std::int32_t> frontier, next;
};

// Whether a body point (table frame) is a tracked object's own (on its posed model surface): a
// hand touching or holding an object is one body cluster with it, and the pixels dropped along
// the object's rim (flying pixels at its edges) must not be given back through its points: they
// lie off its surface and would join the fingers' touched areas. Empty: no objects.
using ObjectPointTest = std::function<bool(const Eigen::Vector3f& p_table)>;

// Adds the dropped rim pixels to `bodies` (their pixels, points_table and bounds_table);
// `kept_pixels`: every pixel preprocess kept (PreprocessResult::above_pixels), so that no pixel of
// another cluster is taken. `height_threshold`: PreprocessConfig::height_threshold. Returns the
// number of pixels added. Throws std::invalid_argument when rays and depth differ in size.
int attach_body_edges(const DepthImage& depth, const std::vector<Eigen::Vector3f>& rays, const Pose& T_table_camera, float height_threshold,
                      const std::vector<int>& kept_pixels, std::vector<Cluster>& bodies, const BodyEdgeConfig& cfg, BodyEdgeScratch& scratch,
                      const ObjectPointTest& object_point = {});

}  // namespace flowput::perception
