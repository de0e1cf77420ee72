// FillPolicy (src/render/fill_policy.h): which way the renderer writes its long fills,
// from the times it is given. The frame's bytes do not depend on it
// (TestFillsWriteExactlyTheirRectangle writes both ways).
#include "src/render/fill_policy.h"

#include <gtest/gtest.h>

#include <thread>
#include <vector>

namespace ell {
namespace {

constexpr std::uint64_t kRun = 1 << 20;  // bytes a run

// Feeds `calls` runs, each taking `stream_ns` or `plain_ns` as it is written; returns how
// many were streamed.
int Feed(FillPolicy& policy, int calls, std::int64_t stream_ns, std::int64_t plain_ns) {
  int streamed = 0;
  for (int i = 0; i < calls; ++i) {
    const bool stream = policy.Stream();
    streamed += stream;
    policy.Record(stream, kRun, stream ? stream_ns : plain_ns);
  }
  return streamed;
}

TEST(FillPolicy, TriesEachWayTwiceFirst) {
  FillPolicy policy;
  const bool want[] = {true, false, true, false};
  for (const bool w : want) {
    const bool stream = policy.Stream();
    EXPECT_EQ(stream, w);
    policy.Record(stream, kRun, 1000);
  }
}

TEST(FillPolicy, TakesTheFasterWayAndTriesTheOtherOneInSixteen) {
  FillPolicy streams;
  Feed(streams, 2 * FillPolicy::kProbes, 1000, 1300);  // streaming 30% faster
  EXPECT_EQ(Feed(streams, 160, 1000, 1300), 150);
  FillPolicy stores;
  Feed(stores, 2 * FillPolicy::kProbes, 1300, 1000);  // ordinary stores faster
  EXPECT_EQ(Feed(stores, 160, 1300, 1000), 10);
  EXPECT_EQ(stores.streamed_bytes(), (FillPolicy::kProbes + 10) * kRun);
  EXPECT_EQ(stores.plain_bytes(), (FillPolicy::kProbes + 150) * kRun);
}

TEST(FillPolicy, FollowsTheMachineWhenTheFasterWayChanges) {
  FillPolicy policy;
  Feed(policy, 64, 1000, 1500);  // streaming faster: this phase of the VM
  EXPECT_TRUE(policy.Stream());
  policy.Record(true, kRun, 3000);  // now streaming slows to twice the ordinary stores
  // The next tries of the other way see it faster; within two of them the policy switches.
  Feed(policy, 2 * int(FillPolicy::kTryEvery), 3000, 1500);
  EXPECT_LE(Feed(policy, 32, 3000, 1500), 2);
}

TEST(FillPolicy, EmptyRunsLeaveItUnchanged) {
  FillPolicy policy;
  policy.Record(true, 0, 1000);
  EXPECT_TRUE(policy.Stream());  // still the first probe
  EXPECT_EQ(policy.streamed_bytes(), 0u);
}

// One policy serves a frame's threads: every run's bytes are counted once, whichever way.
TEST(FillPolicy, CountsEveryThreadsRuns) {
  FillPolicy policy;
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] { Feed(policy, 1000, 1000 + 50 * t, 1500); });
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(policy.streamed_bytes() + policy.plain_bytes(), 4000 * kRun);
  EXPECT_GT(policy.streamed_bytes(), policy.plain_bytes());  // streaming the faster
}

}  // namespace
}  // namespace ell
