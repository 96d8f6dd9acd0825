#pragma once
// The event bus: publishers (the frame thread; the background thread's layout events), many subscribers (one per streaming client),
// each with its own bounded queue. publish() never blocks on a subscriber: a subscriber whose
// queue is full is dropped (it gets the reason and no more events) instead of slowing the
// publisher or the others. Every subscriber sees the events in publish order, numbered by one
// sequence over the whole bus.
//
// Thread safety: every method may be called from any thread.
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "server/event.hpp"

namespace flowput::server {

struct EventBusConfig {
  size_t max_queue = 1024;  // events a subscriber may have waiting before it is dropped
};

// A published event as every subscriber's queue holds it: one shared, immutable copy (a
// subscriber's queue holds pointers, never copies), with a slot for its wire form that the first
// sender makes and the others reuse (grpc_server.cpp serialises each event to protobuf once).
class PublishedEvent {
 public:
  explicit PublishedEvent(Event e) : event(std::move(e)) {}
  const Event event;
  // The wire form: `make(event)` runs once (the first caller; concurrent callers wait for it).
  // Slot 0 is the gRPC stream's protobuf bytes, slot 1 the web socket's JSON (web/ws_session):
  // each protocol has its own slot, so each serialises an event once for all its clients.
  template <typename T, int Slot = 0, typename F>
  std::shared_ptr<const T> wire(F&& make) const {
    static_assert(Slot >= 0 && Slot < 2);
    std::call_once(once_[Slot], [&] { wire_[Slot] = std::shared_ptr<const T>(make(event)); });
    return std::static_pointer_cast<const T>(wire_[Slot]);
  }

 private:
  mutable std::once_flag once_[2];
  mutable std::shared_ptr<const void> wire_[2];
};
using EventPtr = std::shared_ptr<const PublishedEvent>;

// One subscriber's queue. Held by the bus and by the consumer (shared_ptr): either may go first.
class Subscription {
 public:
  enum class State { open, dropped, closed };

  // Waits up to `timeout` for events and moves all waiting ones to the end of `out`. Returns
  // the state: events already queued are delivered before dropped/closed is returned.
  State wait(std::vector<EventPtr>& out, std::chrono::milliseconds timeout);
  State wait(std::vector<Event>& out, std::chrono::milliseconds timeout);  // copies of the events
  // wait() without waiting: moves the events queued now (none once dropped) and returns the state.
  State take(std::vector<EventPtr>& out);
  // Called, outside every lock, each time events are queued here and when the subscription ends
  // (dropped or closed), on the thread that published or ended it: a consumer that does not wait
  // in wait() (grpc_server.cpp's stream reactors) hears of new events this way. It must be quick
  // and must not block (it runs on the publisher's thread: the frame thread). Set it once, before
  // the first take(); an empty function removes it.
  void set_listener(std::function<void()> listener);
  State state() const;
  std::string reason() const;  // why dropped or closed
  size_t queued() const;

 private:
  friend class EventBus;
  explicit Subscription(size_t max_queue) : max_queue_(max_queue) {}
  // Queues the events (no wake-up: the bus notifies after queueing for every subscriber); false:
  // the queue was full, now dropped.
  bool push(const std::vector<EventPtr>& events);
  void notify();
  void end(State s, std::string reason);

  const size_t max_queue_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<EventPtr> queue_;
  State state_ = State::open;
  std::string reason_;
  std::shared_ptr<const std::function<void()>> listener_;  // under mutex_; called outside it
};

class EventBus {
 public:
  explicit EventBus(EventBusConfig cfg = {}) : cfg_(cfg) {}

  // A new subscriber receiving every event published from now on; `initial` (sequence 0)
  // comes first.
  std::shared_ptr<Subscription> subscribe(const std::vector<Event>& initial = {});
  void unsubscribe(const std::shared_ptr<Subscription>& s);
  // Numbers the events, stamps publish_unix_ns and queues them for every subscriber (one shared
  // copy of each), then wakes the subscribers. Any thread may publish (the frame thread its
  // events, the background thread layout events); the sequence orders them.
  void publish(std::vector<Event> events);
  // Ends every subscription (closed, with the reason): server shutdown.
  void close_all(const std::string& reason);

  size_t subscribers() const;
  std::uint64_t dropped() const;
  std::uint64_t published() const;

 private:
  EventBusConfig cfg_;
  mutable std::mutex mutex_;
  std::vector<std::shared_ptr<Subscription>> subs_;
  std::uint64_t sequence_ = 0, dropped_ = 0;
};

}  // namespace flowput::server
