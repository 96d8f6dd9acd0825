#pragma once
// Touch tracking (§4.4): contacts of successive frames → touches with stable ids and down, move
// and up events.
//
//  - Touch or hover: a contact is pressed when its clearance (touch_contacts.hpp) is at most
//    fingertip_clearance + down_sigmas · σ and stays pressed while it is at most
//    fingertip_clearance + up_sigmas · σ (hysteresis: up_sigmas > down_sigmas), with σ the depth
//    noise at the fingertip. The thresholds follow the noise model, not a number picked by hand.
//  - A touch goes down after frames_to_down consecutive pressed frames and up after frames_to_up
//    consecutive frames without a pressed contact: a single noisy frame neither starts nor ends
//    a touch.
//  - Each touch belongs to a body (a hand and its arm); bodies are followed from frame to frame
//    by the nearest centroid, so two hands keep their touches apart.
//  - Position smoothing: the One-Euro filter (Casiez et al., CHI 2012) — an exponential filter
//    whose cut-off rises with speed, so a resting finger is steady and a swipe does not lag.
//
// Not thread-safe: one TouchTracker per camera, fed in time order.
#include <string>
#include <vector>

#include "touch/touch_contacts.hpp"

namespace flowput::touch {

struct TouchTrackerConfig {
  // Metres: where the lowest visible points of a touching fingertip lie above the surface — about
  // its radius, since a camera above sees only its top half (§4.4: 16–20 mm fingertips; the
  // simulator's is 16 mm).
  float fingertip_clearance = 0.008f;
  float down_sigmas = 2.0f;            // pressed below fingertip_clearance + this many σ
  float up_sigmas = 3.5f;              // released above fingertip_clearance + this many σ
  int frames_to_down = 2;              // consecutive pressed frames before down
  int frames_to_up = 2;                // consecutive frames with the contact seen above the release threshold before up
  // Consecutive frames without a pressed contact before up when the contact was not seen at all
  // in some of them (no contact of its body within match_distance): a fingertip whose area a
  // step of find_contacts dropped for a frame or two (a tip too large, a body split) has not
  // lifted, and an up there came back as a second down of the same finger. A lifted finger is
  // seen, above the release threshold, and goes up after frames_to_up (the larger of the two
  // applies).
  int frames_to_up_unseen = 4;
  // Metres: a touch whose contact is not seen counts as lifted (frames_to_up) in a frame where no
  // body point lies within this of its last fingertip centre — the finger has left.
  float lift_radius = 0.015f;
  // Gate (metres): a live touch continues only with a contact of its own body within this distance
  // of its last seen contact — how far a finger moves in a frame (1.2 m/s, a fast swipe, at 30 Hz).
  // A touch whose contact is missing keeps its id and place for frames_to_up − 1 frames and is
  // never moved to a farther contact (another finger of the same hand: that one starts a touch of
  // its own).
  float match_distance = 0.04f;
  float body_match_distance = 0.20f;   // metres a body's centroid may move between frames
  // Metres: a body that no centroid followed (a hand's cluster split or merged, its centroid
  // jumped) takes over the id of the body whose live touch lies within this of one of its
  // contacts, so the touch is not lost and found again as a second one.
  float body_touch_distance = 0.02f;
  // One-Euro filter: cut-off (Hz) = min_cutoff + beta × speed (m/s).
  float min_cutoff_hz = 1.0f;
  float beta = 40.0f;                  // Hz per m/s
  float derivative_cutoff_hz = 1.0f;
};

// Bad values in a TouchTrackerConfig (from a config file): a non-positive distance, frame count
// or cut-off, thresholds in the wrong order (up_sigmas below down_sigmas: no hysteresis, a touch
// released at a clearance that starts it). Throws InputError(where + ": key", reason).
void check_config(const TouchTrackerConfig& cfg, const std::string& where);

enum class TouchPhase { down, move, up };
const char* to_string(TouchPhase p);

struct TouchEvent {
  int touch_id = 0;
  int body_id = 0;                     // stable id of the hand/arm the touch belongs to
  TouchPhase phase = TouchPhase::down;
  double time_s = 0;
  TouchContact contact;                // the latest contact; points smoothed (see below)
  Eigen::Vector3f position_table = Eigen::Vector3f::Zero();   // smoothed touch point, table frame
  Eigen::Vector3f position_object = Eigen::Vector3f::Zero();  // smoothed, object frame
  std::string region;                  // filled by the caller from touch_regions (empty: none)
};

class TouchTracker {
 public:
  explicit TouchTracker(TouchTrackerConfig cfg = {});

  // One frame: its contacts (find_contacts) and the bodies they index. Returns the events of
  // this frame: ups first, then downs and moves. Bodies without contacts are still followed.
  std::vector<TouchEvent> update(const std::vector<TouchContact>& contacts, const std::vector<perception::Cluster>& bodies,
                                 double time_s);

  // Whether a contact counts as pressed (start = true: the threshold to start a touch).
  bool pressed(const TouchContact& c, bool start) const;
  int active_touches() const;
  const TouchTrackerConfig& config() const { return cfg_; }

 private:
  struct Filter {
    Eigen::Vector3f x = Eigen::Vector3f::Zero(), dx = Eigen::Vector3f::Zero();
    bool init = false;
    Eigen::Vector3f step(const Eigen::Vector3f& v, double dt, const TouchTrackerConfig& cfg);
  };
  struct Track {
    int id = 0, body_id = 0;
    int pressed_frames = 0;
    int missed_frames = 0;   // consecutive frames without a pressed contact
    int released_frames = 0; // of those, the frames with its contact seen above the release threshold
    bool down = false;
    TouchContact contact;
    Filter f_table, f_object;
    double time_s = 0;
  };
  struct Body {
    int id;
    Eigen::Vector3f centroid;
  };
  // Whether any body point lies within lift_radius of p.
  bool fingertip_present(const Eigen::Vector3f& p, const std::vector<perception::Cluster>& bodies) const;
  std::vector<int> match_bodies(const std::vector<perception::Cluster>& bodies, const std::vector<TouchContact>& contacts);
  // Per contact the index of the track it continues (-1: none); a contact above the release
  // threshold continues none but marks its track seen (released).
  std::vector<int> match_contacts(const std::vector<TouchContact>& contacts, const std::vector<int>& body_ids, std::vector<char>& released) const;

  TouchTrackerConfig cfg_;
  std::vector<Track> tracks_;
  std::vector<Body> bodies_;
  int next_touch_ = 1, next_body_ = 1;
};

}  // namespace flowput::touch
