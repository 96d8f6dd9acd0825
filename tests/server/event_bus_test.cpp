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
