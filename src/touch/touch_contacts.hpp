#pragma once
// Touch contacts (§4.4): where the body clusters (arms and hands) come close to the table plane or
// to a tracked object's posed model surface, as touch candidates of fingertip size.
//
// For every point of a body cluster, its distance to the table (z) and to each tracked object
// near it (nearest sample of the 2 mm model cloud, point-to-plane). Points on an object's surface
// (|d| within explain_sigmas σ) are the object's own points — a hand touching an object merges
// with it into one cluster — and are set aside. The other points within area_distance of a
// surface are grouped into touched areas (area_link apart, §4.4: 1 cm); an area is kept when
//  - its tip (the points within fingertip_radius above its lowest ones) covers a fingertip's area
//    (§4.4: 5–50 points at 2–2.5 mm; here an area in m², turned into a pixel count at the area's
//    range through the camera's focal length, so it scales with distance and resolution);
//  - it is attached to the rest of the body (a point farther than area_distance from every
//    surface lies within attach_distance): flying pixels along an object's rim are not.
// A camera above sees a fingertip's top, never its underside: the lowest points of a touching
// finger lie about one fingertip radius above the surface. So each contact carries its
// `clearance` (a low order statistic of the area's distances) and the σ of the depth noise there;
// whether that is a touch or a hover is the tracker's decision (touch_tracker.hpp: thresholds from
// the noise model, with hysteresis).
//
// The touch point is the surface point closest to the fingertip's estimated centre: the tip's
// centroid moved back by half a fingertip radius along the view ray (a hemisphere's surface
// centroid lies r/2 from its centre), then projected onto the table or the model surface. On a
// side seen edge-on the camera sees the finger's top, so there the fingertip's centre is a radius
// below the area's closest points (within σ of its clearance), away from the camera. On an
// object's top the centre is fitted instead: a capsule end (sphere and shaft along the finger's
// measured direction) to the hand's points near the tip (fit_fingertip, ContactConfig::
// capsule_fit), and the touch point is the sample whose normal passes through it. On a concave
// top (a valley) it is the surface under the fingertip's centre along the view instead: there
// the nearest surface point lies on a wall (ContactConfig::concave_under).
//
// Frames: table frame (z up, z = 0 the table top) unless a name says _object; metres.
// Pure function; safe to call concurrently with the same database.
#include <string>
#include <vector>

#include "core/camera_model.hpp"
#include "core/pose.hpp"
#include "perception/pipeline.hpp"

namespace flowput::touch {

// Axial depth noise σ(z) of the camera as a table of (range z in metres, σ in metres), linearly
// interpolated and held constant beyond its ends. The default samples the Kinect v2 model of the
// simulator (src/sim/depth_noise.hpp: 0.5 mm + 0.8 mm/m · z at the image centre, normal
// incidence); sim::axial_sigma_table() builds it from any sim::DepthNoiseConfig.
struct DepthSigmaTable {
  std::vector<Eigen::Vector2f> samples = {{0.5f, 0.0009f}, {1.0f, 0.0013f}, {2.0f, 0.0021f}, {4.5f, 0.0041f}};
  // σ at range z (metres). Throws std::invalid_argument when the table is empty.
  float operator()(float z) const;
};

struct ContactConfig {
  DepthSigmaTable sigma;
  // The noise on a fingertip is that of a curved surface seen obliquely: σ(z) × this
  // (the simulator's 1/cos θ, at θ ≈ 60° — the rim of the visible cap).
  float incidence_gain = 2.0f;
  float explain_sigmas = 3.0f;         // |d| within this many σ of a tracked model: the object's own point
  // σ there: the depth noise on the model's surface, σ(z) / cos(incidence) up to incidence_gain ×
  // σ(z) (true), or incidence_gain × σ(z) everywhere (false: a top seen face-on then hides a
  // fingertip's lowest points up to ≈ 8 mm above it, the table none).
  bool explain_by_incidence = false;
  float area_distance = 0.03f;         // metres: points nearer a surface than this are candidates
  float area_link = 0.01f;             // metres between points of one touched area (§4.4: 1 cm)
  float fingertip_radius = 0.009f;     // metres (§4.4: 16–20 mm fingertips)
  // Fingertip-sized tips (§4.4: 5–50 points at 2–2.5 mm resolution, i.e. 5 × (2.25 mm)² to
  // 50 × (2.25 mm)² of surface seen from above), turned into points at each area's range.
  float min_tip_area = 2.5e-5f;        // m²
  float max_tip_area = 4.0e-4f;        // m² (a 16 mm finger end seen slanted: about 16 × 22 mm)
  // A tip point's area is its pixel's footprint at its range, (range / focal)², divided by the
  // sine of the angle between its view ray and the finger's measured axis (step 6), at least
  // min_footprint_sin: a finger seen along its axis (a steep finger, the view running down it)
  // shows each millimetre of its length on 1 / sin of a pixel row, so the same fingertip covers
  // fewer pixels. The area is then that of the finger seen broadside. min_tip_area is tested on
  // that area, max_tip_area on the face-on one (a palm or a group of knuckles is flat and seen
  // face-on). 1 (or no measured axis): the face-on footprint for both.
  float min_footprint_sin = 0.25f;     // dimensionless (0.25: at most 4 × the face-on footprint, a view within 14.5° of the axis)
  // Metres from the tip's centroid to its farthest point: a slanted finger end reaches ≈ 14 mm
  // (half its 16 × 22 mm diagonal), a tip of two fingers' areas joined by a few points between
  // them (the rim pixels under a palm holding an object, perception/body_edges.hpp) 3 cm and more.
  float max_tip_extent = 0.025f;
  // A surface whose normal is within acos(side_view_cos) of perpendicular to the view is a side:
  // its touch point comes from the area's closest points instead of the fingertip's cap.
  float side_view_cos = 0.5f;
  // On a top more concave than the fingertip (mean curvature below −concave_curvature /
  // fingertip_radius: a valley narrower than the finger), the touch point is the surface under
  // the fingertip's centre along the view instead of the surface point nearest to it (on a wall
  // there). false: always the nearest point.
  bool concave_under = true;
  float concave_curvature = 0.1f;      // dimensionless: curvature × fingertip radius (0.1: a curvature radius below 10 fingertip radii)
  // Object tops: the fingertip's centre from a fit of a capsule end (a sphere of fingertip_radius
  // and a shaft along the measured finger direction) to the hand's points near the tip, a few
  // Gauss-Newton steps (fit_fingertip); the touch point is then the model surface point nearest to
  // that sphere — where a resting fingertip touches, on a valley's wall too. Where no finger
  // direction is measured, or the fit fails, the tip's centroid moved back by r/2 along the view
  // (and concave_under) as before. false: never.
  bool capsule_fit = true;
  float capsule_points_radius = 0.025f;  // metres around the tip's centroid: the hand's points the fit uses
  bool capsule_normal_foot = true;
  bool capsule_fit_radius = true;      // fit the radius too (from 0.5 to 1.5 × the configured one)
  float capsule_radius = 0;            // metres: the fitted capsule's radius; 0 = fingertip_radius
  int capsule_iterations = 6;
  float capsule_max_shift = 0.01f;     // metres the fit may move the centre from its start; farther: failed
  float attach_distance = 0.02f;       // metres from the area to the free part of its body
  // A table contact within this many metres (fingertip to fingertip) behind an object contact of
  // the same body (nearer the body's centroid, i.e. the arm) is dropped: when the index finger
  // touches a low side, the curled fingers under the palm come within ≈ 8-11 mm of the table
  // 5-7 cm behind it (0 keeps them). The price: a second finger of the same hand on the table
  // behind its touch on an object is not reported.
  float sibling_distance = 0.10f;
  // Only a finger's end touches: a contact is kept only where its body ends — no more than
  // end_min_points of the body's own points (the tracked objects' and those within
  // end_object_band of an object left out) lie farther than end_beyond ahead of the fingertip
  // along the direction from the body's centroid to it in plan view, within end_radius of the
  // fingertip. A
  // curled finger under the palm has the index finger 4-6 cm ahead of it; a palm, wrist or
  // forearm passing over an object has the hand ahead. Contacts on a held object lifted off the
  // table are not tested (the hand holding it merges with the touching one and lies across it).
  // 0: no such test.
  float end_beyond = 0.02f;            // metres ahead of the fingertip's centre
  float end_radius = 0.09f;            // metres around the fingertip (a hand's length)
  int end_min_points = 8;              // points (a 16 mm finger over 2 cm holds ≈ 50 at 0.95 m)
  float end_object_band = 0.01f;       // metres from a tracked object: its rim's flying pixels, not the hand
  float end_held_lift = 0.01f;         // metres: a held object whose posed bounds clear the table by more is not tested
  // One fingertip, one surface: candidates of any surface form one area, which touches the
  // surface nearer along the finger's measured direction from its rough centre (a finger on a
  // side a few millimetres above the table has points nearer to either; the one it points into
  // is the one it touches). Between contacts that stay apart: a table contact whose finger meets a
  // tracked object first is dropped, and an object contact whose finger meets the table first is
  // dropped when a table contact of the same body lies within compete_distance (metres, between
  // the fingertip estimates). false: areas per nearest surface, every area a contact.
  bool compete_along_finger = true;
  float compete_distance = 0.03f;      // metres
  int clearance_rank = 2;              // the clearance is the k-th smallest distance (0 = the smallest): robust to a flying pixel
  // Finger direction: principal axis of the body's points within this radius of the tip.
  float finger_length = 0.05f;         // metres
  float min_finger_elongation = 3.0f;  // largest / second principal extent for a direction to count
};

// Bad values in a ContactConfig (from a config file): a non-positive length, radius or area,
// thresholds in the wrong order (max_tip_area below min_tip_area, concave_curvature negative, an
// empty or unsorted σ table). Throws InputError(where + ": key", reason); `where` names the file
// (and section) it came from.
void check_config(const ContactConfig& cfg, const std::string& where);

enum class SurfaceKind { table, object };
const char* to_string(SurfaceKind k);

struct TouchContact {
  int body = -1;                        // index into FrameResult::bodies
  SurfaceKind surface = SurfaceKind::table;
  int object_id = 0;                    // TrackedObject::id when surface == object
  int model = -1;                       // ModelDatabase index, -1 for the table
  std::string model_name;
  Eigen::Vector3f point_table = Eigen::Vector3f::Zero();   // touch point on the surface
  Eigen::Vector3f point_object = Eigen::Vector3f::Zero();  // the same in the object frame (= table frame for the table)
  Eigen::Vector3f normal_table = Eigen::Vector3f::UnitZ(); // surface normal there
  int sample = -1;                      // nearest tracking-cloud sample (objects), -1 for the table
  int triangle = -1;                    // its source triangle
  Eigen::Vector3f fingertip_table = Eigen::Vector3f::Zero();  // estimated fingertip centre
  float clearance = 0;                  // metres between the area's lowest points and the surface
  float tip_height = 0;                 // metres from the surface to the estimated fingertip centre
  float curvature = 0;                  // 1/m: mean curvature under the fingertip (object tops; > 0 convex, < 0 concave)
  float sigma = 0;                      // metres: σ of the depth noise on the fingertip (incidence_gain applied)
  float range = 0;                      // metres from the camera
  int area_points = 0, tip_points = 0;
  float tip_area = 0;                   // m²: the tip's area on the finger (step 3, ContactConfig::min_footprint_sin)
  float beyond = 0;                     // metres the body reaches on ahead of the fingertip (step 9; the end_min_points-th farthest)
  bool has_finger = false;              // the finger's direction could be measured
  Eigen::Vector3f finger_tip = Eigen::Vector3f::Zero();   // the finger's end (table frame)
  Eigen::Vector3f finger_base = Eigen::Vector3f::Zero();  // finger_length back along it
  Eigen::Vector3f finger_dir = Eigen::Vector3f::Zero();   // unit, base → tip
};

struct ContactStats {
  int body_points = 0;
  int near_points = 0;  // body points close enough to a surface to be classified (the rest: free at a glance)
  int explained_points = 0, candidate_points = 0;
  int areas = 0, rejected_small = 0, rejected_large = 0, rejected_detached = 0, rejected_sibling = 0;
  int rejected_behind_surface = 0;  // step 7: the finger meets another surface first
  int rejected_not_end = 0;         // step 9: the body reaches on beyond the contact (a curled finger, a palm, an arm)
};

struct ContactResult {
  std::vector<TouchContact> contacts;
  ContactStats stats;
};

// The camera as the contact search needs it: where it is and its focal length in pixels.
struct ContactCamera {
  Eigen::Vector3f position_table = Eigen::Vector3f(0.0f, -0.05f, 0.95f);
  float focal_px = 366.0f;
  static ContactCamera from(const CameraModel& camera, const Pose& T_table_camera);
};

// The centre of a fingertip seen as the end of a capsule: a sphere of `radius` on a shaft of the
// same radius running back from it along -dir (dir: unit, base → tip). Gauss-Newton on the
// centre (dir and radius fixed) from `start`, minimising Σ w (distance to the capsule's axis
// part − radius)² over `points` (a half-line behind the centre, the centre itself beyond it),
// Huber weights at `huber` metres. Every point constrains the centre across the finger; only
// those on the cap (beyond the centre along dir) along it — without them it stays where it
// started along the finger (a little damping). `ok` is false with fewer than 6 points, a
// singular system or a centre more than max_shift from the start; `centre` is then `start`.
struct FingertipFit {
  Eigen::Vector3f centre = Eigen::Vector3f::Zero();
  float radius = 0;  // metres: the radius (fitted with fit_radius, else the one given)
  float rms = 0;    // metres: RMS residual of the points at the end
  int points = 0;
  int cap_points = 0;  // points on the sphere's side of the centre (beyond it along dir)
  bool ok = false;
};
FingertipFit fit_fingertip(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3f& start, const Eigen::Vector3f& dir, float radius,
                           int iterations = 6, float huber = 0.0025f, float max_shift = 0.01f, bool fit_radius = false);

// The tracking-cloud sample whose normal line passes through c (object frame): from the sample
// nearest to c, a few steps of "the sample nearest to c's foot on this sample's tangent plane".
// Where a sphere around c rests on the surface it is the nearest sample; where the sphere would
// reach into a concave surface's other wall it is still the sample the sphere sits on along its
// normal. -1 when the model has no samples.
int sample_normal_through(const perception::ObjectModel& m, const Eigen::Vector3f& c, int iterations = 5);

// `objects` with status lost are ignored. An empty body or one far from everything gives no
// contacts. Throws std::invalid_argument for an object whose model index is not in `db`.
ContactResult find_contacts(const std::vector<perception::Cluster>& bodies, const std::vector<perception::TrackedObject>& objects,
                            const perception::ModelDatabase& db, const ContactCamera& camera, const ContactConfig& cfg = {});

}  // namespace flowput::touch
