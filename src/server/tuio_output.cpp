#include "server/tuio_output.hpp"

#include <lo/lo.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/error.hpp"

namespace flowput::server {

namespace {
constexpr float kTwoPi = 6.28318530718f;

float wrap_2pi(float a) {
  a = std::fmod(a, kTwoPi);
  return a < 0 ? a + kTwoPi : a;
}
// a - b wrapped into (-π, π].
float angle_diff(float a, float b) {
  float d = std::fmod(a - b, kTwoPi);
  if (d > kTwoPi / 2) d -= kTwoPi;
  if (d <= -kTwoPi / 2) d += kTwoPi;
  return d;
}
}  // namespace

TuioOutput::TuioOutput(Runtime& runtime, TuioConfig cfg) : rt_(runtime), cfg_(std::move(cfg)) {
  const std::string where = "--tuio " + cfg_.target;
  const auto colon = cfg_.target.rfind(':');
  if (colon == std::string::npos || colon == 0) throw InputError(where, "expected HOST:PORT, e.g. 127.0.0.1:3333");
  const std::string host = cfg_.target.substr(0, colon), port = cfg_.target.substr(colon + 1);
  if (port.empty() || port.size() > 5 || !std::all_of(port.begin(), port.end(), [](unsigned char c) { return std::isdigit(c); }) ||
      std::stoi(port) < 1 || std::stoi(port) > 65535)
    throw InputError(where, "the port must be a number 1..65535, got '" + port + "'");
  check_tuio_area(cfg_, where);
  address_ = lo_address_new(host.c_str(), port.c_str());
  if (!address_) throw InputError(where, "liblo cannot make a UDP address of it");
  sub_ = rt_.subscribe(true);
  thread_ = std::thread([this] { run(); });
}

TuioOutput::~TuioOutput() { stop(); }

void TuioOutput::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (sub_) rt_.unsubscribe(sub_);
  sub_.reset();
  if (address_) lo_address_free(static_cast<lo_address>(address_));
  address_ = nullptr;
}

TuioStats TuioOutput::stats() const {
  TuioStats s;
  s.bundles = bundles_;
  s.send_errors = send_errors_;
  s.resubscribed = resubscribed_;
  s.fseq = last_fseq_;
  return s;
}

Eigen::Vector2f TuioOutput::normalised(const Eigen::Vector3f& p) const {
  return {(p.x() - cfg_.x_min) / (cfg_.x_max - cfg_.x_min), (cfg_.y_max - p.y()) / (cfg_.y_max - cfg_.y_min)};
}

void TuioOutput::run() {
  using Clock = std::chrono::steady_clock;
  std::vector<Event> batch;
  auto last_cursors = Clock::now(), last_objects = Clock::now();
  const auto keepalive = std::chrono::duration<double>(cfg_.keepalive_s);
  while (!stop_) {
    if (!sub_) {
      // Dropped (fell behind) or closed: start again from the current objects.
      sub_ = rt_.subscribe(true);
      cursors_.clear();
      ++resubscribed_;
    }
    batch.clear();
    const Subscription::State st = sub_->wait(batch, std::chrono::milliseconds(50));
    // Layout events are not TUIO's (and come from another thread, with their own frame numbers).
    std::erase_if(batch, [](const Event& e) { return is_layout(e.kind); });
    // One frame's events at a time (the initial state has sequence 0 and counts as one frame).
    for (size_t i = 0; i < batch.size();) {
      size_t j = i + 1;
      while (j < batch.size() && batch[j].frame == batch[i].frame && (batch[j].sequence == 0) == (batch[i].sequence == 0)) ++j;
      const std::vector<Event> one(batch.begin() + static_cast<std::ptrdiff_t>(i), batch.begin() + static_cast<std::ptrdiff_t>(j));
      bool touches = false, objects = false;
      for (const Event& e : one) (is_touch(e.kind) ? touches : objects) = true;
      frame(one);
      if (touches) last_cursors = Clock::now();
      if (objects) last_objects = Clock::now();
      i = j;
    }
    if (st != Subscription::State::open) {
      rt_.unsubscribe(sub_);
      sub_.reset();
      if (st == Subscription::State::closed) break;  // the server is shutting down
    }
    const auto now = Clock::now();
    if (now - last_cursors > keepalive) {
      std::vector<int> all;
      for (const auto& [id, c] : cursors_) all.push_back(id);
      send_cursors(all, -1);
      last_cursors = now;
    }
    if (now - last_objects > keepalive) {
      std::vector<int> all;
      for (const auto& [id, o] : objects_) all.push_back(id);
      send_objects(all, -1);
      last_objects = now;
    }
  }
}

void TuioOutput::frame(const std::vector<Event>& events) {
  std::vector<int> cursors_changed, objects_changed;
  bool touches = false, objects = false;
  for (const Event& e : events) {
    if (is_touch(e.kind)) {
      touches = true;
      const TouchInfo& t = e.touch;
      if (t.phase == TouchPhase::up) {
        cursors_.erase(t.touch_id);
        continue;
      }
      const Eigen::Vector2f p = normalised(t.point_table);
      auto it = cursors_.find(t.touch_id);
      if (it == cursors_.end()) {
        Cursor c;
        c.session = next_session_++;
        c.p = p;
        c.t = e.time_s;
        cursors_[t.touch_id] = c;
      } else {
        Cursor& c = it->second;
        const double dt = e.time_s - c.t;
        if (dt > 0) {
          const Eigen::Vector2f v = (p - c.p) / static_cast<float>(dt);
          c.accel = static_cast<float>((v.norm() - c.v.norm()) / dt);
          c.v = v;
        }
        c.p = p;
        c.t = e.time_s;
      }
      cursors_changed.push_back(t.touch_id);
    } else {
      objects = true;
      const ObjectInfo& o = e.object;
      if (e.kind == EventKind::object_lost) {
        objects_.erase(o.object_id);
        continue;
      }
      const Eigen::Vector3f pos = o.T_table_object.translation();
      const Eigen::Matrix3f R = o.T_table_object.linear();
      const Eigen::Vector2f p = normalised(pos);
      const float angle = wrap_2pi(-std::atan2(R(1, 0), R(0, 0)));
      auto it = objects_.find(o.object_id);
      if (it == objects_.end()) {
        Object n;
        n.session = next_session_++;
        it = objects_.emplace(o.object_id, n).first;
        it->second.p = p;
        it->second.angle = angle;
        it->second.t = e.time_s;
      } else {
        Object& b = it->second;
        const double dt = e.time_s - b.t;
        if (dt > 0) {
          const Eigen::Vector2f v = (p - b.p) / static_cast<float>(dt);
          const float turn = angle_diff(angle, b.angle) / kTwoPi / static_cast<float>(dt);
          b.accel = static_cast<float>((v.norm() - b.v.norm()) / dt);
          b.turn_accel = static_cast<float>((turn - b.turn_rate) / dt);
          b.v = v;
          b.turn_rate = turn;
        }
        b.p = p;
        b.angle = angle;
        b.t = e.time_s;
      }
      it->second.class_id = o.model_id;
      objects_changed.push_back(o.object_id);
    }
  }
  const std::int32_t fseq = ++fseq_;
  if (touches) send_cursors(cursors_changed, fseq);
  if (objects) send_objects(objects_changed, fseq);
  last_fseq_ = fseq;
}

void TuioOutput::send_cursors(const std::vector<int>& changed, std::int32_t fseq) {
  lo_bundle b = lo_bundle_new(LO_TT_IMMEDIATE);
  lo_message source = lo_message_new();
  lo_message_add_string(source, "source");
  lo_message_add_string(source, cfg_.source.c_str());
  lo_bundle_add_message(b, "/tuio/2Dcur", source);
  lo_message alive = lo_message_new();
  lo_message_add_string(alive, "alive");
  for (const auto& [id, c] : cursors_) lo_message_add_int32(alive, c.session);
  lo_bundle_add_message(b, "/tuio/2Dcur", alive);
  std::vector<int> ids = changed;
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  for (int id : ids) {
    const auto it = cursors_.find(id);
    if (it == cursors_.end()) continue;
    const Cursor& c = it->second;
    lo_message set = lo_message_new();
    lo_message_add_string(set, "set");
    lo_message_add_int32(set, c.session);
    lo_message_add_float(set, c.p.x());
    lo_message_add_float(set, c.p.y());
    lo_message_add_float(set, c.v.x());
    lo_message_add_float(set, c.v.y());
    lo_message_add_float(set, c.accel);
    lo_bundle_add_message(b, "/tuio/2Dcur", set);
  }
  lo_message seq = lo_message_new();
  lo_message_add_string(seq, "fseq");
  lo_message_add_int32(seq, fseq);
  lo_bundle_add_message(b, "/tuio/2Dcur", seq);
  send(b);
}

void TuioOutput::send_objects(const std::vector<int>& changed, std::int32_t fseq) {
  lo_bundle b = lo_bundle_new(LO_TT_IMMEDIATE);
  lo_message source = lo_message_new();
  lo_message_add_string(source, "source");
  lo_message_add_string(source, cfg_.source.c_str());
  lo_bundle_add_message(b, "/tuio/2Dobj", source);
  lo_message alive = lo_message_new();
  lo_message_add_string(alive, "alive");
  for (const auto& [id, o] : objects_) lo_message_add_int32(alive, o.session);
  lo_bundle_add_message(b, "/tuio/2Dobj", alive);
  std::vector<int> ids = changed;
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  for (int id : ids) {
    const auto it = objects_.find(id);
    if (it == objects_.end()) continue;
    const Object& o = it->second;
    lo_message set = lo_message_new();
    lo_message_add_string(set, "set");
    lo_message_add_int32(set, o.session);
    lo_message_add_int32(set, o.class_id);
    lo_message_add_float(set, o.p.x());
    lo_message_add_float(set, o.p.y());
    lo_message_add_float(set, o.angle);
    lo_message_add_float(set, o.v.x());
    lo_message_add_float(set, o.v.y());
    lo_message_add_float(set, o.turn_rate);
    lo_message_add_float(set, o.accel);
    lo_message_add_float(set, o.turn_accel);
    lo_bundle_add_message(b, "/tuio/2Dobj", set);
  }
  lo_message seq = lo_message_new();
  lo_message_add_string(seq, "fseq");
  lo_message_add_int32(seq, fseq);
  lo_bundle_add_message(b, "/tuio/2Dobj", seq);
  send(b);
}

void TuioOutput::send(void* bundle) {
  lo_bundle b = static_cast<lo_bundle>(bundle);
  // UDP: a send fails only locally (no route, buffer full); the next frame's bundle carries the
  // full alive list again, so nothing is retried.
  if (lo_send_bundle(static_cast<lo_address>(address_), b) < 0) ++send_errors_;
  else ++bundles_;
  lo_bundle_free_recursive(b);
}

}  // namespace flowput::server
