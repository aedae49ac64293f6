// The receive side's hand-overs to the tick, under two threads at full speed
// (run under ThreadSanitizer by the `tsan` preset, and plainly elsewhere):
// the target mailbox never gives a torn or an older target, the command queue
// gives every command once and in order.
#include <atomic>
#include <thread>

#include "daemon.hpp"
#include "test_support.hpp"

namespace pcc::test {
namespace {

TEST(Mailbox, TheLatestTargetIsNeverTornNorOlder) {
  LatestTarget box;
  const std::int64_t n = std::max<std::int64_t>(200000, cases() * 100);
  // The writer goes on past n until the reader has read often enough: on a
  // busy machine the writer's n writes can all pass before the reader's first
  // read, and then nothing concurrent was checked.
  constexpr std::int64_t kMinReads = 100;
  std::atomic<std::int64_t> reads_seen{0}, written{0};
  std::atomic<bool> done{false};
  std::thread writer([&] {
    std::int64_t k = 0;
    while (k < n || reads_seen.load(std::memory_order_relaxed) < kMinReads) {
      ++k;
      ReceivedTarget t;
      t.seq = k;
      t.utime = 3 * k;
      for (int i = 0; i < 3; ++i) t.position[i] = double(k) + i;
      for (int i = 0; i < 4; ++i) t.orientation[i] = double(k) * (i + 1);
      box.write(t);
      if (k >= n) std::this_thread::yield();
    }
    written = k;
    done = true;
  });
  std::int64_t last = 0, reads = 0, torn = 0, backwards = 0;
  for (;;) {
    const bool finished = done.load();
    ReceivedTarget t;
    while (box.read(&t)) {
      ++reads;
      reads_seen.store(reads, std::memory_order_relaxed);
      bool whole = t.utime == 3 * t.seq;
      for (int i = 0; i < 3; ++i) whole = whole && t.position[i] == double(t.seq) + i;
      for (int i = 0; i < 4; ++i) whole = whole && t.orientation[i] == double(t.seq) * (i + 1);
      torn += !whole;
      backwards += t.seq <= last;
      last = t.seq;
    }
    if (finished) break;
  }
  writer.join();
  EXPECT_EQ(torn, 0);
  EXPECT_EQ(backwards, 0);
  EXPECT_EQ(last, written.load()) << "the newest target was not read last";
  EXPECT_GE(reads, kMinReads);
  std::cout << "[pcc] mailbox: " << written.load() << " written, " << reads << " read, none torn or older\n";
}

TEST(Mailbox, EveryCommandOnceAndInOrder) {
  CommandQueue q;
  const int n = std::max(200000, cases() * 100);
  std::atomic<bool> done{false};
  std::atomic<int> dropped{0};
  std::thread writer([&] {
    for (int k = 0; k < n; ++k) {
      ReceivedCommand c{static_cast<std::int8_t>(k % 4 + 1), k};
      while (!q.push(c)) {  // full: the real receive side counts a drop; here it waits, to check every one
        dropped.fetch_add(1, std::memory_order_relaxed);
        std::this_thread::yield();
      }
    }
    done = true;
  });
  std::int64_t expected = 0;
  int bad = 0;
  for (;;) {
    const bool finished = done.load();
    ReceivedCommand c;
    while (q.pop(&c)) {
      bad += c.receive_mono_ns != expected || c.command != static_cast<std::int8_t>(expected % 4 + 1);
      ++expected;
    }
    if (finished && expected == n) break;
  }
  writer.join();
  EXPECT_EQ(bad, 0);
  EXPECT_EQ(expected, n);
  std::cout << "[pcc] command queue: " << n << " in order (writer found it full " << dropped.load() << " times)\n";
}

}  // namespace
}  // namespace pcc::test
