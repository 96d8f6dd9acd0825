// The event bus alone: order, numbering, and a full queue dropping only its own subscriber.
#include <gtest/gtest.h>

#include "server/event_bus.hpp"

using namespace flowput::server;

namespace {
std::vector<Event> events(int n) {
  std::vector<Event> v(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) v[static_cast<size_t>(k)].object.object_id = k;
  return v;
}
}  // namespace

TEST(EventBus, EverySubscriberGetsEveryEventInOrder) {
  EventBus bus({.max_queue = 100});
  auto a = bus.subscribe(), b = bus.subscribe();
  bus.publish(events(3));
  bus.publish(events(2));
  for (auto& s : {a, b}) {
    std::vector<Event> got;
    EXPECT_EQ(s->wait(got, std::chrono::milliseconds(0)), Subscription::State::open);
    ASSERT_EQ(got.size(), 5u);
    for (size_t k = 0; k < got.size(); ++k) EXPECT_EQ(got[k].sequence, k + 1);
    EXPECT_EQ(got[3].object.object_id, 0);
  }
  EXPECT_EQ(bus.published(), 5u);
}

TEST(EventBus, AFullQueueDropsOnlyThatSubscriber) {
  EventBus bus({.max_queue = 4});
  auto slow = bus.subscribe(), fast = bus.subscribe();
  std::vector<Event> got;
  for (int k = 0; k < 6; ++k) {
    bus.publish(events(1));
    fast->wait(got, std::chrono::milliseconds(0));
  }
  EXPECT_EQ(got.size(), 6u);
  std::vector<Event> none;
  EXPECT_EQ(slow->wait(none, std::chrono::milliseconds(0)), Subscription::State::dropped);
  EXPECT_TRUE(none.empty()) << "a dropped subscriber gets nothing more, not a stream with a gap";
  EXPECT_NE(slow->reason().find("4 events"), std::string::npos) << slow->reason();
  EXPECT_EQ(bus.dropped(), 1u);
  EXPECT_EQ(bus.subscribers(), 1u);
}

TEST(EventBus, InitialStateComesFirstAndCloseEnds) {
  EventBus bus;
  auto s = bus.subscribe(events(2));
  bus.publish(events(1));
  std::vector<Event> got;
  s->wait(got, std::chrono::milliseconds(0));
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[0].sequence, 0u);
  EXPECT_EQ(got[1].sequence, 0u);
  EXPECT_EQ(got[2].sequence, 1u);
  bus.close_all("bye");
  EXPECT_EQ(s->wait(got, std::chrono::milliseconds(0)), Subscription::State::closed);
  EXPECT_EQ(s->reason(), "bye");
}

// One shared copy of each event for every subscriber, and its wire form made once for all.
TEST(EventBus, EventsAreSharedAndTheirWireFormMadeOnce) {
  EventBus bus;
  auto a = bus.subscribe(), b = bus.subscribe();
  bus.publish(events(1));
  std::vector<EventPtr> got_a, got_b;
  a->wait(got_a, std::chrono::milliseconds(0));
  b->wait(got_b, std::chrono::milliseconds(0));
  ASSERT_EQ(got_a.size(), 1u);
  ASSERT_EQ(got_b.size(), 1u);
  EXPECT_EQ(got_a[0].get(), got_b[0].get()) << "not a copy per subscriber";
  int made = 0;
  auto make = [&](const Event& e) {
    ++made;
    return std::make_shared<const std::string>("seq " + std::to_string(e.sequence));
  };
  const auto wa = got_a[0]->wire<std::string>(make), wb = got_b[0]->wire<std::string>(make);
  EXPECT_EQ(made, 1);
  EXPECT_EQ(wa.get(), wb.get());
  EXPECT_EQ(*wa, "seq 1");
}

// The listener (how grpc_server.cpp's stream reactors hear of events without a thread waiting
// per subscriber): called once per publish after the events are queued, and when the
// subscription is dropped or closed; take() hands over what is queued without waiting.
TEST(EventBus, ListenerHearsEachPublishAndTheEnd) {
  EventBus bus({.max_queue = 4});
  auto a = bus.subscribe(), b = bus.subscribe();
  int heard_a = 0, heard_b = 0;
  size_t queued_when_heard = 0;
  a->set_listener([&] {
    ++heard_a;
    queued_when_heard = a->queued();
  });
  b->set_listener([&] { ++heard_b; });
  bus.publish(events(2));
  EXPECT_EQ(heard_a, 1);
  EXPECT_EQ(queued_when_heard, 2u) << "the listener ran before its events were queued";
  std::vector<EventPtr> got;
  EXPECT_EQ(a->take(got), Subscription::State::open);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0]->event.sequence, 1u);
  EXPECT_EQ(got[1]->event.sequence, 2u);
  got.clear();
  EXPECT_EQ(a->take(got), Subscription::State::open);
  EXPECT_TRUE(got.empty());
  // b never takes: three more overflow its 4 and drop it; the listener hears that too.
  bus.publish(events(3));
  EXPECT_EQ(heard_b, 2);
  EXPECT_EQ(b->state(), Subscription::State::dropped);
  EXPECT_EQ(b->take(got), Subscription::State::dropped);
  EXPECT_TRUE(got.empty()) << "a dropped subscriber gets nothing after the gap";
  // Closing ends a with its listener called; a removed listener is not called.
  b->set_listener({});
  bus.close_all("bye");
  EXPECT_EQ(heard_a, 3);
  EXPECT_EQ(heard_b, 2);
  EXPECT_EQ(a->take(got), Subscription::State::closed);
  EXPECT_EQ(got.size(), 3u) << "events queued before the close are still handed over";
}
