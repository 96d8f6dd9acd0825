#pragma once
// A known object inside a body cluster (§9.3): a tangible carried in by a hand, or picked up
// before it was ever recognised, is part of the arm's cluster (the cluster reaches the image
// border, §4.1.3) and never reaches recognition. find_object_in_body() looks for each model of the
// database at the body's far end and says whether one fits there.
//
// The cue: an arm enters the view from its border and a hand holds what it carries at its far
// end, so the object lies within its own size of the body's point farthest (in the table plane)
// from where the body crosses the border. Widths and heights do not separate an arm from an
// object robustly (a 6 cm box is as wide as a wrist, and a hand may hold it from above, from the
// side or by a corner); the model does. So the far end only seeds the search: for each model,
// poses with its footprint's axes along and across the body's direction, its front at the far end
// and its top at the height seen there, are aligned in 6 DoF (the object may be tilted in the
// hand) on the body's points around them, then refined on the points the model explains (the
// rest is the hand). The best is accepted only when the tracker's confidence (tracker.hpp:
// confidence_of, along the camera's rays, the hand in front counting as an occluder) holds on
// every term and most of the model is in view: a model fitted to a palm or a forearm explains
// its visible surface badly or leaves a large residual.
//
// Frames: body points and poses in the table frame (z up, z = 0 the table top), metres.
// Pure function; thread-safe as long as the database is not changed meanwhile.
#include <string>
#include <vector>

#include "core/pose.hpp"
#include "perception/preprocess.hpp"
#include "perception/recognition.hpp"
#include "perception/tracker.hpp"

namespace flowput::perception {

struct BodySplitConfig {
  bool enabled = true;  // on by default: on cluttered_table (two bare hands) a search costs ≈ 1.2 M instructions a body, no ICP (min_front_width)
  // Cost bounds: a body is searched at most every n-th frame, and only when it has this many
  // points (an object of the smallest supported size, 3 × 3 cm, is ≈ 130 pixels at 95 cm; an
  // arm reaching in alone is several hundred more).
  int every_frames = 3;
  int min_body_points = 500;
  // Seeds: the model's front this far behind the body's far end (metres; the far end is the
  // 99th percentile of the distances from the border entry, a few pixels inside the real end).
  float front_inset = 0.0f;
  // The cheap rejection before any ICP: a seed is aligned only when the body's front band — from
  // front_band.x() to front_band.y() of the model's extent along the body behind the far end (at
  // most front_band_max) —
  // is at least min_front_width × the model's extent across the body wide (5th–95th percentile
  // of the points across it). 0: off. A pointing finger's front is 16 mm; the smallest supported
  // object (3 cm) needs 1.8 cm.
  float min_front_width = 0.6f;                          // 0..1 of the model's extent across the body
  Eigen::Vector2f front_band = Eigen::Vector2f(0.05f, 0.3f);  // 0..1 of the model's extent along the body
  float front_band_max = 0.03f;  // metres: the band's depth at most (a long model's 30 % would reach a pointing hand's knuckles)
  // Metres: crop around a seed, and for the polish. Within ObjectModelConfig::fast_margin (1.2 cm),
  // so that every point's nearest sample comes from the model's grid: with the tracker's 2 cm
  // the points beyond fell back to the k-d tree, and the search cost 4× as much.
  float box_margin = 0.012f;
  // ICP cut-offs from a seed (metres). Not the tracker's 5 cm start: the hand on the object's top
  // lies 1–3 cm above it and, within a wide cut-off, lifted the fit by as much. The seeds are
  // within a centimetre or two of the object (their error measured on carry_in: 1–3 mm).
  std::vector<float> cutoffs = {0.015f, 0.008f};
  // Acceptance of the refined best pose (tracker.hpp: Confidence).
  float min_confidence = 0.7f;       // 0..1, the product of the terms
  float min_explained = 0.85f;       // 0..1, visible model cells explained by a point at their range
  float min_free_space = 0.9f;       // 0..1
  float max_rms = 0.0025f;           // metres: trimmed inlier RMS of the refined pose (≈ 2 σ of Kinect v2 noise at 1 m)
  float min_unoccluded = 0.4f;       // 0..1: visible model cells / (visible + occluded by the hand)
  float explained_distance = 0.005f; // metres: body points this close to the model surface are the object's (refinement)
};

struct BodySplitResult {
  bool found = false;
  int model = -1;                         // index into the database
  Pose T_table_object = Pose::Identity(); // the object's pose (6 DoF: it may be tilted in the hand)
  Confidence confidence;                  // of the accepted (or best rejected) pose
  float rms = 0;                          // metres, trimmed inlier RMS of that pose
  int object_points = 0;                  // body points the model explains there (the object's; the rest is the arm)
  int hypotheses = 0;                     // seeds aligned (all models)
  int narrow = 0;                         // seeds skipped before ICP: the body's front narrower than the model (min_front_width)
  std::string reason;                     // why nothing was found (empty when found)
};

// `body`: a cluster that touches the image border (Cluster::touches_border), `image_width` ×
// `image_height` the depth image's size (its pixels index that image), `border_margin_px` as in
// PreprocessConfig. `tracker` supplies the ICP schedule and the confidence's settings (camera
// position, noise). Returns the best-fitting model when it passes every check of `cfg`.
BodySplitResult find_object_in_body(const Cluster& body, int image_width, int image_height, int border_margin_px, const ModelDatabase& db,
                                    const TrackerConfig& tracker, const BodySplitConfig& cfg = {});

}  // namespace flowput::perception
