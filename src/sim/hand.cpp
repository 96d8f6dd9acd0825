#include "sim/hand.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/angles.hpp"
#include "sim/random.hpp"
#include "sim/shapes.hpp"

namespace flowput::sim {

const char* to_string(HandShape s) { return s == HandShape::finger ? "finger" : "capsule"; }

const char* to_string(HandPart::Kind k) {
  switch (k) {
    case HandPart::index_finger: return "index finger";
    case HandPart::curled_finger: return "curled finger";
    case HandPart::thumb: return "thumb";
    case HandPart::palm: return "palm";
    case HandPart::forearm: return "forearm";
    case HandPart::upper_arm: return "upper arm";
  }
  return "?";
}

HandGeometry hand_geometry_for(const std::string& shape, float finger_width, std::uint64_t seed, size_t hand_index) {
  HandGeometry g;
  if (shape == "capsule") g.shape = HandShape::capsule;
  else if (shape != "finger") throw std::invalid_argument("hand shape '" + shape + "': expected finger or capsule");
  if (g.shape == HandShape::capsule) {
    if (finger_width > 0) g.finger_radius = finger_width / 2;
    return g;
  }
  SplitMix64 r(mix_seed(seed, 0x4a4e44, hand_index));
  const float width = r.uniform(0.014f, 0.020f);  // drawn even when given: the other draws stay the same
  g.finger_radius = (finger_width > 0 ? finger_width : width) / 2;
  g.pip_bend_deg = r.uniform(10.0f, 35.0f);
  g.dip_bend_deg = r.uniform(5.0f, 20.0f);
  g.tip_taper = r.uniform(0.76f, 0.88f);
  g.flatten = r.uniform(0.76f, 0.88f);
  return g;
}

namespace {

// The hand's frame and the index finger's joints. dir: the last phalanx's direction; side: across
// the finger (horizontal when the finger is not vertical); up: the finger's back.
struct Layout {
  Eigen::Vector3f dir, up, side, fwd_h;
  Eigen::Vector3f knuckle, pip, dip, end, tip;  // finger: MCP, PIP, DIP, end ring centre, extreme end
  Eigen::Vector3f d_prox, d_mid;                // finger: phalanx directions
  float a_knuckle = 0, a_pip = 0, a_dip = 0, a_end = 0;  // half widths
};

Eigen::Vector3f up_of(const Eigen::Vector3f& dir) {
  Eigen::Vector3f up = Eigen::Vector3f::UnitZ() - Eigen::Vector3f::UnitZ().dot(dir) * dir;
  if (up.squaredNorm() < 1e-6f) up = dir.unitOrthogonal();
  return up.normalized();
}

Layout layout(const HandPose& pose, const HandGeometry& g) {
  Layout L;
  L.dir = pose.finger_dir.normalized();
  L.up = up_of(L.dir);
  L.side = L.dir.cross(L.up).normalized();
  if (g.shape == HandShape::capsule) {
    L.tip = L.end = L.dip = L.pip = pose.fingertip;
    L.knuckle = pose.fingertip - L.dir * g.finger_length;
    L.d_prox = L.d_mid = L.dir;
    L.a_knuckle = L.a_pip = L.a_dip = L.a_end = g.finger_radius;
  } else {
    // Flexion turns each phalanx down against the one before it: going back from the end, each
    // one turns up about the side axis.
    auto turn_up = [&](const Eigen::Vector3f& d, float deg) {
      const Eigen::Vector3f u = L.side.cross(d).normalized();
      return (std::cos(deg * kDeg) * d + std::sin(deg * kDeg) * u).normalized();
    };
    L.d_mid = turn_up(L.dir, g.dip_bend_deg);
    L.d_prox = turn_up(L.d_mid, g.pip_bend_deg);
    L.a_dip = g.finger_radius;
    L.a_end = g.finger_radius * g.tip_taper;
    L.a_pip = g.finger_radius * g.pip_widen;
    L.a_knuckle = g.finger_radius * g.knuckle_widen;
    L.end = pose.fingertip;
    L.tip = L.end + L.dir * (g.end_length * L.a_end);
    const float distal = std::max(g.finger_length - g.proximal_length - g.middle_length, g.end_length * L.a_end + 0.004f);
    L.dip = L.tip - L.dir * distal;
    L.pip = L.dip - L.d_mid * g.middle_length;
    L.knuckle = L.pip - L.d_prox * g.proximal_length;
  }
  // The palm stays level-ish: its forward axis is the proximal phalanx's direction flattened by half.
  L.fwd_h = Eigen::Vector3f(L.d_prox.x(), L.d_prox.y(), 0.5f * L.d_prox.z()).normalized();
  return L;
}

// One cross-section of the finger: an ellipse of half width a (along side) and half thickness b
// (along the local back), centred on c, perpendicular to d; nail: the nail's band stands out.
struct Ring {
  Eigen::Vector3f c, d;
  float a, b;
  bool nail;
};

void add_rings(std::vector<Ring>& rings, const Eigen::Vector3f& p0, const Eigen::Vector3f& p1, float a0, float a1, float f0, float f1,
               float max_step, bool skip_first) {
  const float len = (p1 - p0).norm();
  const int n = std::max(1, static_cast<int>(std::ceil(len / max_step)));
  const Eigen::Vector3f d = (p1 - p0).normalized();
  for (int k = skip_first ? 1 : 0; k <= n; ++k) {
    const float t = static_cast<float>(k) / static_cast<float>(n);
    const float a = a0 + (a1 - a0) * t;
    rings.push_back({p0 + (p1 - p0) * t, d, a, a * (f0 + (f1 - f0) * t), false});
  }
}

// A closed tube through the rings with a pole at each end, wound outwards.
TriangleMesh tube(const std::vector<Ring>& rings, const Eigen::Vector3f& back_pole, const Eigen::Vector3f& front_pole, const Eigen::Vector3f& side,
                  const HandGeometry& g, int segments) {
  TriangleMesh m;
  const float nail_cos = g.nail_width;  // the nail spans |cos φ| ≤ this across the back
  for (const Ring& r : rings) {
    const Eigen::Vector3f u = side.cross(r.d).normalized();  // the finger's back at this ring
    for (int k = 0; k < segments; ++k) {
      const float phi = 2.0f * kPi * static_cast<float>(k) / static_cast<float>(segments);
      const float c = std::cos(phi), s = std::sin(phi);
      const float raise = r.nail && s > 0 && std::abs(c) <= nail_cos ? g.nail_thickness : 0.0f;
      m.vertices.push_back(r.c + side * (r.a * c) + u * (r.b * s + raise));
    }
  }
  const int n = static_cast<int>(rings.size());
  const int back = static_cast<int>(m.vertices.size());
  m.vertices.push_back(back_pole);
  m.vertices.push_back(front_pole);
  const int front = back + 1;
  auto at = [&](int i, int k) { return i * segments + (k % segments); };
  for (int k = 0; k < segments; ++k) {
    m.triangles.emplace_back(back, at(0, k), at(0, k + 1));
    for (int i = 0; i + 1 < n; ++i) {
      m.triangles.emplace_back(at(i, k), at(i + 1, k), at(i + 1, k + 1));
      m.triangles.emplace_back(at(i, k), at(i + 1, k + 1), at(i, k + 1));
    }
    m.triangles.emplace_back(at(n - 1, k), front, at(n - 1, k + 1));
  }
  if (m.signed_volume() < 0)
    for (auto& t : m.triangles) std::swap(t[1], t[2]);
  return m;
}

TriangleMesh finger_mesh(const Layout& L, const HandGeometry& g) {
  constexpr float kStep = 0.006f;  // metres between rings (the renderer wants short edges)
  std::vector<Ring> rings;
  // Behind the knuckle a short rounded end (inside the palm).
  for (int k = 2; k >= 1; --k) {
    const float th = static_cast<float>(k) * 0.5f * kPi / 3.0f;
    rings.push_back({L.knuckle - L.d_prox * (0.5f * L.a_knuckle * std::sin(th)), L.d_prox, L.a_knuckle * std::cos(th),
                     L.a_knuckle * g.joint_flatten * std::cos(th), false});
  }
  add_rings(rings, L.knuckle, L.pip, L.a_knuckle, L.a_pip, g.joint_flatten, g.joint_flatten, kStep, false);
  rings.back().d = (L.d_prox + L.d_mid).normalized();  // the joint's ring halves the bend
  add_rings(rings, L.pip, L.dip, L.a_pip, L.a_dip, g.joint_flatten, g.flatten, kStep, true);
  rings.back().d = (L.d_mid + L.dir).normalized();
  // The last phalanx, with a ring just behind and one at the nail's base (its edge is a step).
  const float distal = (L.end - L.dip).norm();
  const float nail_from = std::max(0.001f, (L.tip - L.dip).norm() - g.nail_length);
  std::vector<float> at;
  const int n = std::max(1, static_cast<int>(std::ceil(distal / kStep)));
  for (int k = 1; k <= n; ++k) at.push_back(distal * static_cast<float>(k) / static_cast<float>(n));
  if (nail_from < distal - 0.0006f) {
    at.push_back(nail_from - 0.0003f);
    at.push_back(nail_from);
    std::sort(at.begin(), at.end());
    at.erase(std::unique(at.begin(), at.end(), [](float a, float b) { return std::abs(a - b) < 0.0002f; }), at.end());
  }
  for (const float s : at) {
    const float t = s / distal;
    const float a = L.a_dip + (L.a_end - L.a_dip) * t;
    rings.push_back({L.dip + L.dir * s, L.dir, a, a * g.flatten, s >= nail_from});
  }
  // The rounded end: a half ellipsoid of length end_length · a_end; the nail reaches over it.
  const float c = g.end_length * L.a_end;
  for (int k = 1; k <= 4; ++k) {
    const float th = static_cast<float>(k) * 0.5f * kPi / 5.0f;
    const float shrink = std::cos(th);
    rings.push_back({L.end + L.dir * (c * std::sin(th)), L.dir, L.a_end * shrink, L.a_end * g.flatten * shrink, shrink > 0.5f});
  }
  const Eigen::Vector3f back_pole = L.knuckle - L.d_prox * (0.5f * L.a_knuckle);
  return tube(rings, back_pole, L.tip, L.side, g, 20);
}

// The hand's other parts, from the knuckle back (shared by hand_mesh and hand_parts).
struct Body {
  Eigen::Vector3f curled_base[3], curled_bend[3];
  float curled_radius[3];
  Eigen::Vector3f thumb0, thumb1;
  Eigen::Vector3f palm_c, wrist, elbow;
  Eigen::Matrix3f palm_R;
};

Body body(const Layout& L, const HandPose& pose, const HandGeometry& g) {
  Body b;
  // Curled middle, ring and little fingers below the knuckles, the thumb to the inside.
  for (int k = 1; k <= 3; ++k) {
    b.curled_base[k - 1] = L.knuckle - L.side * (0.021f * k) - L.up * 0.004f;
    b.curled_bend[k - 1] = b.curled_base[k - 1] + L.fwd_h * 0.028f - L.up * 0.022f;
    b.curled_radius[k - 1] = g.finger_radius * (1.0f - 0.06f * k);
  }
  b.thumb0 = L.knuckle + L.side * 0.015f - L.fwd_h * 0.05f - L.up * 0.01f;
  b.thumb1 = b.thumb0 + L.fwd_h * 0.035f + L.side * 0.012f - L.up * 0.015f;
  // The palm: an ellipsoid behind the knuckles.
  b.palm_c = L.knuckle - L.fwd_h * (g.palm_length / 2) - L.side * 0.03f + L.up * 0.004f;
  b.palm_R.col(0) = L.fwd_h;
  b.palm_R.col(2) = (L.up - L.up.dot(L.fwd_h) * L.fwd_h).normalized();
  b.palm_R.col(1) = b.palm_R.col(2).cross(b.palm_R.col(0));
  // Forearm from the wrist towards the shoulder, then the upper arm out of view.
  b.wrist = b.palm_c - L.fwd_h * (g.palm_length / 2 + 0.01f);
  const Eigen::Vector3f to_shoulder = pose.shoulder - b.wrist;
  b.elbow = b.wrist + to_shoulder.normalized() * std::min(g.wrist_to_elbow, to_shoulder.norm());
  return b;
}

float segment_distance(const Eigen::Vector3f& p, const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  const Eigen::Vector3f ab = b - a;
  const float len2 = ab.squaredNorm();
  const float t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0f, 1.0f) : 0.0f;
  return (p - (a + ab * t)).norm();
}

}  // namespace

TriangleMesh index_finger_mesh(const HandPose& pose, const HandGeometry& g) {
  const Layout L = layout(pose, g);
  if (g.shape == HandShape::capsule) return capsule(L.knuckle, pose.fingertip, g.finger_radius, 12);
  return finger_mesh(L, g);
}

TriangleMesh hand_mesh(const HandPose& pose, const HandGeometry& g) {
  const Layout L = layout(pose, g);
  const Body b = body(L, pose, g);
  TriangleMesh m = g.shape == HandShape::capsule ? capsule(L.knuckle, pose.fingertip, g.finger_radius, 12) : finger_mesh(L, g);
  for (int k = 0; k < 3; ++k) append(m, capsule(b.curled_base[k], b.curled_bend[k], b.curled_radius[k], 10));
  append(m, capsule(b.thumb0, b.thumb1, 0.009f, 10));
  TriangleMesh palm = ellipsoid(g.palm_length / 2, g.palm_width / 2, g.palm_thickness / 2, 2);
  for (auto& v : palm.vertices) v = b.palm_R * v + b.palm_c;
  append(m, palm);
  append(m, capsule(b.wrist, b.elbow, g.arm_radius * 0.8f, 14));
  append(m, capsule(b.elbow, pose.shoulder, g.arm_radius, 14));
  return m;
}

std::vector<HandPart> hand_parts(const HandPose& pose, const HandGeometry& g) {
  const Layout L = layout(pose, g);
  const Body b = body(L, pose, g);
  std::vector<HandPart> parts;
  if (g.shape == HandShape::capsule) {
    parts.push_back({HandPart::index_finger, L.knuckle, pose.fingertip, g.finger_radius});
  } else {
    parts.push_back({HandPart::index_finger, L.knuckle, L.pip, L.a_knuckle});
    parts.push_back({HandPart::index_finger, L.pip, L.dip, L.a_pip});
    parts.push_back({HandPart::index_finger, L.dip, L.end, L.a_dip});
  }
  for (int k = 0; k < 3; ++k) parts.push_back({HandPart::curled_finger, b.curled_base[k], b.curled_bend[k], b.curled_radius[k]});
  parts.push_back({HandPart::thumb, b.thumb0, b.thumb1, 0.009f});
  // The palm: three segments along its length across its width, of half its thickness.
  const Eigen::Vector3f along = b.palm_R.col(0) * (g.palm_length / 2 - g.palm_thickness / 2);
  for (int k = -1; k <= 1; ++k) {
    const Eigen::Vector3f c = b.palm_c + b.palm_R.col(1) * (static_cast<float>(k) * g.palm_width / 3);
    parts.push_back({HandPart::palm, c - along, c + along, g.palm_thickness / 2});
  }
  parts.push_back({HandPart::forearm, b.wrist, b.elbow, g.arm_radius * 0.8f});
  parts.push_back({HandPart::upper_arm, b.elbow, pose.shoulder, g.arm_radius});
  return parts;
}

float distance_to_hand(const std::vector<HandPart>& parts, const Eigen::Vector3f& p, HandPart::Kind* kind) {
  float best = std::numeric_limits<float>::infinity();
  for (const HandPart& part : parts) {
    const float d = segment_distance(p, part.p0, part.p1) - part.radius;
    if (d < best) {
      best = d;
      if (kind) *kind = part.kind;
    }
  }
  return best;
}

Eigen::Vector3f finger_support(const HandGeometry& g, const Eigen::Vector3f& dir, const Eigen::Vector3f& normal) {
  const Eigen::Vector3f n = normal.normalized();
  if (g.shape == HandShape::capsule) return -g.finger_radius * n;
  HandPose pose;
  pose.fingertip = Eigen::Vector3f::Zero();
  pose.finger_dir = dir;
  const TriangleMesh m = index_finger_mesh(pose, g);
  Eigen::Vector3f best = m.vertices.front();
  for (const auto& v : m.vertices)
    if (v.dot(n) < best.dot(n)) best = v;
  return best;
}

}  // namespace flowput::sim
