#include "server/event_bus.hpp"

#include <algorithm>

namespace flowput::server {

const char* to_string(EventKind k) {
  switch (k) {
    case EventKind::object_recognised: return "object_recognised";
    case EventKind::object_moved: return "object_moved";
    case EventKind::object_lost: return "object_lost";
    case EventKind::touch: return "touch";
    case EventKind::element_layout: return "element_layout";
  }
  return "?";
}

bool is_touch(EventKind k) { return k == EventKind::touch; }
bool is_layout(EventKind k) { return k == EventKind::element_layout; }
bool is_object(EventKind k) { return !is_touch(k) && !is_layout(k); }

const char* to_string(TouchPhase p) {
  switch (p) {
    case TouchPhase::down: return "down";
    case TouchPhase::move: return "move";
    case TouchPhase::up: return "up";
  }
  return "?";
}

std::int64_t unix_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

Subscription::State Subscription::wait(std::vector<EventPtr>& out, std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  cv_.wait_for(lock, timeout, [&] { return !queue_.empty() || state_ != State::open; });
  // A dropped subscriber gets nothing more: the events it could not take in time are gone, so
  // delivering the rest would leave a silent gap.
  if (state_ == State::dropped) return state_;
  out.insert(out.end(), std::make_move_iterator(queue_.begin()), std::make_move_iterator(queue_.end()));
  queue_.clear();
  return state_;
}

Subscription::State Subscription::take(std::vector<EventPtr>& out) {
  std::lock_guard lock(mutex_);
  if (state_ == State::dropped) return state_;  // as in wait(): nothing after a gap
  out.insert(out.end(), std::make_move_iterator(queue_.begin()), std::make_move_iterator(queue_.end()));
  queue_.clear();
  return state_;
}

void Subscription::set_listener(std::function<void()> listener) {
  std::lock_guard lock(mutex_);
  listener_ = listener ? std::make_shared<const std::function<void()>>(std::move(listener)) : nullptr;
}

void Subscription::notify() {
  std::shared_ptr<const std::function<void()>> l;
  {
    std::lock_guard lock(mutex_);
    l = listener_;
  }
  cv_.notify_all();
  if (l) (*l)();
}

Subscription::State Subscription::wait(std::vector<Event>& out, std::chrono::milliseconds timeout) {
  std::vector<EventPtr> got;
  const State st = wait(got, timeout);
  for (const EventPtr& e : got) out.push_back(e->event);
  return st;
}

Subscription::State Subscription::state() const {
  std::lock_guard lock(mutex_);
  return state_;
}

std::string Subscription::reason() const {
  std::lock_guard lock(mutex_);
  return reason_;
}

size_t Subscription::queued() const {
  std::lock_guard lock(mutex_);
  return queue_.size();
}

bool Subscription::push(const std::vector<EventPtr>& events) {
  std::lock_guard lock(mutex_);
  if (state_ != State::open) return true;
  if (queue_.size() + events.size() > max_queue_) {
    state_ = State::dropped;
    reason_ = "dropped: the client did not keep up (" + std::to_string(max_queue_) + " events waiting for it)";
    queue_.clear();
    return false;
  }
  queue_.insert(queue_.end(), events.begin(), events.end());
  return true;
}

void Subscription::end(State s, std::string reason) {
  {
    std::lock_guard lock(mutex_);
    if (state_ != State::open) return;
    state_ = s;
    reason_ = std::move(reason);
  }
  notify();
}

std::shared_ptr<Subscription> EventBus::subscribe(const std::vector<Event>& initial) {
  auto s = std::shared_ptr<Subscription>(new Subscription(std::max<size_t>(cfg_.max_queue, initial.size() + 1)));
  std::vector<EventPtr> first;
  for (const Event& e : initial) first.push_back(std::make_shared<const PublishedEvent>(e));
  std::lock_guard lock(mutex_);
  if (!first.empty()) s->push(first);
  subs_.push_back(s);
  return s;
}

void EventBus::unsubscribe(const std::shared_ptr<Subscription>& s) {
  s->end(Subscription::State::closed, "unsubscribed");
  std::lock_guard lock(mutex_);
  subs_.erase(std::remove(subs_.begin(), subs_.end(), s), subs_.end());
}

void EventBus::publish(std::vector<Event> events) {
  if (events.empty()) return;
  std::vector<EventPtr> shared;
  shared.reserve(events.size());
  std::vector<std::shared_ptr<Subscription>> wake;
  {
    std::lock_guard lock(mutex_);
    const std::int64_t now = unix_now_ns();
    for (Event& e : events) {
      e.sequence = ++sequence_;
      e.publish_unix_ns = now;
      shared.push_back(std::make_shared<const PublishedEvent>(std::move(e)));
    }
    // Subscribers that are dropped here leave the list; their consumer still holds them and sees why.
    wake.reserve(subs_.size());
    std::erase_if(subs_, [&](const std::shared_ptr<Subscription>& s) {
      const bool ok = s->push(shared);
      wake.push_back(s);  // a dropped one is woken too (its consumer ends the stream)
      if (!ok) {
        ++dropped_;
        return true;
      }
      return s->state() != Subscription::State::open;
    });
  }
  // Every queue is filled before the first consumer wakes (a woken consumer taking this core does
  // not hold up the others' events), and outside every lock.
  for (const auto& s : wake) s->notify();
}

void EventBus::close_all(const std::string& reason) {
  std::vector<std::shared_ptr<Subscription>> subs;
  {
    std::lock_guard lock(mutex_);
    subs.swap(subs_);
  }
  for (auto& s : subs) s->end(Subscription::State::closed, reason);  // their listeners run outside the bus' lock
}

size_t EventBus::subscribers() const {
  std::lock_guard lock(mutex_);
  return subs_.size();
}

std::uint64_t EventBus::dropped() const {
  std::lock_guard lock(mutex_);
  return dropped_;
}

std::uint64_t EventBus::published() const {
  std::lock_guard lock(mutex_);
  return sequence_;
}

}  // namespace flowput::server
