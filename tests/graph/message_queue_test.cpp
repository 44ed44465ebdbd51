#include "lib/graph/message_queue.h"

#include <atomic>
#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "msgs/image_msg.h"

namespace relume::graph {
namespace {

Envelope Make(int64_t stamp) {
  auto m = std::make_shared<msgs::ImageMsg>();
  m->header.stamp_ns = stamp;
  m->image = cv::Mat(4, 4, CV_8UC3);
  return Envelope{std::shared_ptr<const msgs::ImageMsg>(m), stamp};
}

TEST(QueuePolicy, ZeroCapacityIsRejected) {
  EXPECT_THROW(QueuePolicy::KeepLast(0), std::invalid_argument);
  EXPECT_THROW(QueuePolicy::Blocking(0), std::invalid_argument);
}

TEST(MessageQueue, KeepLastDropsOldestAndCountsEachDrop) {
  MessageQueue q("t", typeid(msgs::ImageMsg), QueuePolicy::KeepLast(3));
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(q.Push(Make(i)));
  EXPECT_EQ(q.stats().dropped, 7u);
  EXPECT_EQ(q.stats().pushed, 10u);
  for (int expected : {7, 8, 9}) {
    auto e = q.TryPop();
    ASSERT_TRUE(e);
    EXPECT_EQ(e->stamp_ns, expected);
  }
  EXPECT_FALSE(q.TryPop());
}

TEST(MessageQueue, BlockingAppliesBackPressureUntilConsumerPops) {
  MessageQueue q("t", typeid(msgs::ImageMsg), QueuePolicy::Blocking(2));
  ASSERT_TRUE(q.Push(Make(0)));
  ASSERT_TRUE(q.Push(Make(1)));
  std::atomic<bool> waiting{false};
  std::atomic<bool> pushed{false};
  std::thread producer([&] {
    q.Push(Make(2), &waiting);
    pushed = true;
  });
  // The producer must be parked, not done, while the queue is full.
  for (int i = 0; i < 200 && !waiting; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_TRUE(waiting.load());
  EXPECT_FALSE(pushed.load());
  auto first = q.TryPop();
  ASSERT_TRUE(first);
  EXPECT_EQ(first->stamp_ns, 0);
  producer.join();
  EXPECT_TRUE(pushed.load());
  EXPECT_EQ(q.stats().dropped, 0u);
  EXPECT_EQ(q.TryPop()->stamp_ns, 1);
  EXPECT_EQ(q.TryPop()->stamp_ns, 2);
}

TEST(MessageQueue, PassesThePayloadPointerNotACopy) {
  MessageQueue q("t", typeid(msgs::ImageMsg), QueuePolicy::KeepLast(1));
  auto m = std::make_shared<msgs::ImageMsg>();
  m->image = cv::Mat(480, 640, CV_8UC3);
  const void* payload = m.get();
  const void* pixels = m->image.data;
  q.Push(Envelope{std::shared_ptr<const msgs::ImageMsg>(m), 5});
  auto e = q.TryPop();
  ASSERT_TRUE(e);
  auto back = std::static_pointer_cast<const msgs::ImageMsg>(std::move(e->payload));
  EXPECT_EQ(back.get(), payload);
  EXPECT_EQ(static_cast<const void*>(back->image.data), pixels);
  EXPECT_EQ(m.use_count(), 2);  // ours and the popped one: nobody else holds a copy
}

TEST(MessageQueue, CloseLetsTheConsumerDrainThenFinish) {
  MessageQueue q("t", typeid(msgs::ImageMsg), QueuePolicy::Blocking(4));
  q.Push(Make(0));
  q.Close();
  EXPECT_FALSE(q.Push(Make(1))) << "a closed queue accepts nothing";
  EXPECT_FALSE(q.Finished());
  EXPECT_TRUE(q.TryPop());
  EXPECT_TRUE(q.Finished());
}

TEST(MessageQueue, AbortReleasesABlockedPublisher) {
  MessageQueue q("t", typeid(msgs::ImageMsg), QueuePolicy::Blocking(1));
  q.Push(Make(0));
  std::atomic<bool> result{true};
  std::thread producer([&] { result = q.Push(Make(1)); });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  q.Abort();
  producer.join();
  EXPECT_FALSE(result.load());
  EXPECT_TRUE(q.Finished());
}

TEST(MessageQueue, LookReportsHeadAndClosedTogether) {
  MessageQueue q("t", typeid(msgs::ImageMsg), QueuePolicy::KeepLast(2));
  EXPECT_FALSE(q.Look().head_stamp_ns);
  q.Push(Make(42));
  q.Close();
  auto p = q.Look();
  ASSERT_TRUE(p.head_stamp_ns);
  EXPECT_EQ(*p.head_stamp_ns, 42);
  EXPECT_TRUE(p.closed);
}

}  // namespace
}  // namespace relume::graph
