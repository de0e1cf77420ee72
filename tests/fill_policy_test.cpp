// FillPolicy (src/render/fill_policy.h): which way the renderer writes its long fills,
// from the times it is given, a window at a time. The frame's bytes do not depend on it
// (TestFillsWriteExactlyTheirRectangle writes both ways, Render.NonTemporalClearsWrite-
// TheSameBytes renders both ways).
#include "src/render/fill_policy.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <thread>
#include <vector>

namespace ell {
namespace {

constexpr std::uint64_t kRun = 1 << 20;   // bytes a run
constexpr std::uint64_t kWindow = 8 * kRun;  // eight runs a window, for these tests

// Feeds `windows` windows of runs, each run taking `stream_ns` or `plain_ns` as it is
// written; returns the ways of the windows, streamed true, and checks that each window's
// runs were all written its way.
std::vector<bool> Feed(FillPolicy& policy, int windows, std::int64_t stream_ns,
                       std::int64_t plain_ns) {
  std::vector<bool> ways;
  for (int w = 0; w < windows; ++w) {
    const bool way = policy.Stream();
    for (std::uint64_t r = 0; r < kWindow / kRun; ++r) {
      const bool stream = policy.Stream();
      EXPECT_EQ(stream, way) << "window " << w << ", run " << r;
      policy.Record(stream, kRun, stream ? stream_ns : plain_ns);
    }
    ways.push_back(way);
  }
  return ways;
}

int Count(const std::vector<bool>& ways, bool way) {
  return int(std::count(ways.begin(), ways.end(), way));
}

// A fresh policy fed its first three windows (two streamed, one ordinary) and then `windows`
// more, every run at these times: how many of those went `way` (streamed true).
int WindowsOfWay(std::int64_t stream_ns, std::int64_t plain_ns, int windows, bool way) {
  FillPolicy policy(kWindow);
  Feed(policy, 3, stream_ns, plain_ns);
  return Count(Feed(policy, windows, stream_ns, plain_ns), way);
}

TEST(FillPolicy, StreamsTwoWindowsThenTriesOrdinaryStores) {
  FillPolicy policy(kWindow);
  const std::vector<bool> ways = Feed(policy, 3, 1000, 1000);
  EXPECT_EQ(ways, (std::vector<bool>{true, true, false}));
  EXPECT_EQ(policy.windows(), 3u);
  EXPECT_EQ(policy.streamed_bytes(), 2 * kWindow);
  EXPECT_EQ(policy.plain_bytes(), kWindow);
}

TEST(FillPolicy, TakesTheFasterWayAndTriesTheOtherOneInSixteenWindows) {
  FillPolicy streams(kWindow);
  Feed(streams, 3, 1000, 1300);  // streaming 30% faster
  EXPECT_EQ(Count(Feed(streams, 160, 1000, 1300), false), 10);
  FillPolicy stores(kWindow);
  Feed(stores, 3, 1300, 1000);  // ordinary stores faster
  EXPECT_EQ(Count(Feed(stores, 160, 1300, 1000), true), 10);
  EXPECT_EQ(stores.streamed_bytes(), (2 + 10) * kWindow);
  EXPECT_EQ(stores.plain_bytes(), (1 + 150) * kWindow);
}

TEST(FillPolicy, FollowsTheMachineWhenTheFasterWayChanges) {
  FillPolicy policy(kWindow);
  // Streaming faster, this phase of the VM: ordinary stores tried in windows 2 and 16 only.
  EXPECT_EQ(Count(Feed(policy, 32, 1000, 1500), false), 2);
  // Now streaming slows to twice the ordinary stores: the next windows of streaming and the
  // next try of the other way see it, and within two tries the policy switches.
  Feed(policy, 2 * int(FillPolicy::kTryEvery), 3000, 1500);
  EXPECT_LE(Count(Feed(policy, 32, 3000, 1500), true), 2);
}

// A streamed window slowed by something not its own (what ran before it, the VM) does not
// hand the fills to ordinary stores: a way's speed is its best recent window. Here every
// other streamed window takes 2.5 times as long; ordinary stores, between the two, are
// tried in one window in sixteen only (a mean of the last windows had taken them for
// every window after a slow one).
TEST(FillPolicy, ASlowStreamedWindowDoesNotHandTheFillsToOrdinaryStores) {
  FillPolicy policy(kWindow);
  Feed(policy, 3, 1000, 1400);  // windows 0-1 streamed, 2 ordinary
  int streamed = 0;
  std::vector<bool> ways;
  for (int w = 0; w < 64; ++w) {
    const bool stream = policy.Stream();
    const std::int64_t ns = stream ? (streamed++ % 2 == 0 ? 2500 : 1000) : 1400;
    for (std::uint64_t r = 0; r < kWindow / kRun; ++r) policy.Record(stream, kRun, ns);
    ways.push_back(stream);
  }
  EXPECT_EQ(Count(ways, false), 4);  // windows 16, 32, 48, 64
}

// Ways far apart (the slower more than kFarRatio times the faster) try the other way in one
// window in kTryEveryFar, either way round.
TEST(FillPolicy, WaysFarApartTryTheOtherOneInSixtyFourWindows) {
  EXPECT_EQ(WindowsOfWay(1000, 2000, 128, false), 2);  // windows 64 and 128
  EXPECT_EQ(WindowsOfWay(2000, 1000, 128, true), 2);
}

// Ordinary stores take the fills only when faster by more than kOrdinaryMargin: their tries
// time without their last write-backs. 10% faster is not enough; 20% is.
TEST(FillPolicy, OrdinaryStoresWinOnlyByAMargin) {
  EXPECT_EQ(WindowsOfWay(1100, 1000, 32, false), 2);  // the tries only
  EXPECT_EQ(WindowsOfWay(1250, 1000, 32, true), 2);
}

// A run begun in one window and recorded after the next began counts in its way's bytes
// but not in the new window, whose time and bytes are its own way's.
TEST(FillPolicy, ARunOfTheWindowBeforeCountsOnlyInBytes) {
  FillPolicy policy(kWindow);
  Feed(policy, 2, 1000, 1000);
  ASSERT_FALSE(policy.Stream());  // window 2 tries ordinary stores
  policy.Record(true, kRun, 1'000'000);  // a straggler of window 1, very slow
  EXPECT_EQ(policy.streamed_bytes(), 2 * kWindow + kRun);
  EXPECT_EQ(policy.windows(), 2u);
  Feed(policy, 1, 1000, 1500);  // window 2 closes on its own eight runs
  EXPECT_EQ(policy.windows(), 3u);
  EXPECT_TRUE(policy.Stream());  // streaming (1000) faster, the straggler left out
}

TEST(FillPolicy, EmptyRunsLeaveItUnchanged) {
  FillPolicy policy(kWindow);
  policy.Record(true, 0, 1000);
  EXPECT_TRUE(policy.Stream());
  EXPECT_EQ(policy.streamed_bytes(), 0u);
  EXPECT_EQ(policy.windows(), 0u);
}

// One policy serves every thread: every run's bytes are counted once, whichever way.
TEST(FillPolicy, CountsEveryThreadsRuns) {
  FillPolicy policy(kWindow);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (int i = 0; i < 1000; ++i) {
        const bool stream = policy.Stream();
        policy.Record(stream, kRun, stream ? 1000 + 50 * t : 1500);
      }
    });
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(policy.streamed_bytes() + policy.plain_bytes(), 4000 * kRun);
  EXPECT_GT(policy.streamed_bytes(), policy.plain_bytes());  // streaming the faster
  // Windows close on every thread's runs (a run begun under the window before, which a
  // switch of way leaves to another thread, counts only in bytes).
  EXPECT_GE(policy.windows(), 4000 * kRun / kWindow / 2);
}

}  // namespace
}  // namespace ell
