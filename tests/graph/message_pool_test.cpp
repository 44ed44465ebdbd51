// MessagePool: a message is written over only once its consumers have let go of it (and of its
// pixels, for an image), on their threads too; while they hold it the pool makes another; beyond
// its capacity it keeps none.
#include "lib/graph/message_pool.h"

#include <atomic>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "msgs/image_msg.h"

namespace relume::graph {
namespace {

struct Buffer {
  std::vector<int> data;
};

TEST(MessagePool, AMessageIsReusedOnlyOnceNoConsumerHoldsIt) {
  MessagePool<Buffer> pool(2);
  std::shared_ptr<const Buffer> held;
  const Buffer* first = nullptr;
  {
    auto m = pool.Acquire();
    m->data.assign(1000, 1);
    first = m.get();
    held = m;  // a consumer keeps it
  }
  auto second = pool.Acquire();
  EXPECT_NE(second.get(), first) << "a held message was handed out to be written over";
  EXPECT_EQ(held->data[999], 1);
  const Buffer* second_ptr = second.get();
  second.reset();
  // The second is free again, the first still held: the second comes back, storage and all.
  auto third = pool.Acquire();
  EXPECT_EQ(third.get(), second_ptr);
  third.reset();
  held.reset();
  auto fourth = pool.Acquire();
  EXPECT_EQ(fourth.get(), first);
  EXPECT_EQ(fourth->data.capacity(), 1000u) << "its storage was kept";
  EXPECT_EQ(pool.made(), 2u);
  EXPECT_EQ(pool.reused(), 2u);
  EXPECT_EQ(pool.kept(), 2u);
}

TEST(MessagePool, PastItsCapacityItMakesMessagesItDoesNotKeep) {
  MessagePool<Buffer> pool(1);
  auto a = pool.Acquire();
  auto b = pool.Acquire();  // a is held: b is new, and not kept
  EXPECT_NE(a.get(), b.get());
  EXPECT_EQ(pool.kept(), 1u);
  const Buffer* b_ptr = b.get();
  b.reset();
  auto c = pool.Acquire();  // a still held, b was never kept
  EXPECT_NE(c.get(), a.get());
  EXPECT_EQ(pool.made(), 3u);
  EXPECT_EQ(pool.reused(), 0u);
  (void)b_ptr;
}

// An image message is free only when no consumer's cv::Mat still shares its pixels, even after
// the consumer let go of the message itself (a viewer keeping its last frame).
TEST(MessagePool, AnImagesPixelsAreNotWrittenOverWhileAConsumerKeepsThem) {
  MessagePool<msgs::ImageMsg> pool(2);
  auto unshared = [](const msgs::ImageMsg& m) { return msgs::PixelsUnshared(m.image); };
  cv::Mat kept;
  const msgs::ImageMsg* first = nullptr;
  {
    auto m = pool.Acquire(unshared);
    m->image.create(4, 4, CV_32FC1);
    m->image.setTo(1.0f);
    first = m.get();
    std::shared_ptr<const msgs::ImageMsg> published = m;
    m.reset();
    kept = published->image;  // the consumer keeps the pixels, not the message
  }
  auto second = pool.Acquire(unshared);
  EXPECT_NE(second.get(), first) << "pixels a consumer kept were handed out to be written over";
  second->image.create(4, 4, CV_32FC1);
  second->image.setTo(2.0f);
  EXPECT_EQ(kept.at<float>(3, 3), 1.0f);
  second.reset();
  kept.release();
  auto third = pool.Acquire(unshared);
  EXPECT_EQ(third.get(), first);
  EXPECT_EQ(pool.made(), 2u) << "a free message was not reused";
  const uchar* pixels = third->image.data;
  third->image.create(4, 4, CV_32FC1);
  EXPECT_EQ(third->image.data, pixels) << "its pixels were not kept";
}

// Consumers on other threads release what they read; the producer's writes never land in a
// message a consumer still reads (each consumer checks that the whole message is still the one
// it was given).
TEST(MessagePool, ConsumersOnOtherThreadsNeverSeeTheirMessageWrittenOver) {
  MessagePool<Buffer> pool(4);
  constexpr int kMessages = 2000, kSize = 512;
  std::atomic<int> torn{0};
  std::vector<std::thread> consumers;
  for (int k = 0; k < kMessages; ++k) {
    auto m = pool.Acquire();
    m->data.assign(kSize, k);
    std::shared_ptr<const Buffer> msg = m;
    m.reset();
    if (consumers.size() == 3) {
      consumers.front().join();
      consumers.erase(consumers.begin());
    }
    consumers.emplace_back([msg = std::move(msg), k, &torn]() mutable {
      for (int pass = 0; pass < 3; ++pass) {
        for (int v : msg->data) torn += v != k;
      }
      msg.reset();
    });
  }
  for (auto& t : consumers) t.join();
  EXPECT_EQ(torn.load(), 0);
  EXPECT_GT(pool.reused(), kMessages / 2u) << "freed messages were not reused";
  EXPECT_LE(pool.kept(), 4u);
}

}  // namespace
}  // namespace relume::graph
