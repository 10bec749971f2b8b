#include "rcnav/core/context.h"

#include <gtest/gtest.h>

#include <atomic>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "rcnav/core/rng.h"

namespace rcnav {

static std::vector<double> work(ExecutionContext& ctx, std::size_t n) {
  std::vector<double> out(n);
  ctx.parallel_for(n, [&](std::size_t i) {
    RngStream r(make_key(5, i));
    double s = 0;
    for (int k = 0; k < 1000; ++k) s += r.normal();
    out[i] = s;
  });
  return out;
}

TEST(ExecutionContext, EveryIndexRunsOnceAndResultsMatchAcrossThreadCounts) {
  ExecutionContext one(1), two(2), four(4);
  auto a = work(one, 257), b = work(two, 257), c = work(four, 257);
  EXPECT_EQ(a, b);
  EXPECT_EQ(a, c);
  std::vector<std::atomic<int>> hits(1000);
  two.parallel_for(1000, [&](std::size_t i, int w) {
    ASSERT_GE(w, 0);
    ASSERT_LT(w, 2);
    hits[i]++;
  });
  for (auto& h : hits) EXPECT_EQ(h.load(), 1);
}

TEST(ExecutionContext, ExceptionsPropagateAndPoolStaysUsable) {
  ExecutionContext ctx(2);
  EXPECT_THROW(ctx.parallel_for(100, [](std::size_t i) {
    if (i == 37) throw std::runtime_error("boom");
  }),
               std::runtime_error);
  std::atomic<int> n{0};
  ctx.parallel_for(50, [&](std::size_t) { n++; });
  EXPECT_EQ(n.load(), 50);
}

TEST(ExecutionContext, NestedCallsRunSerially) {
  ExecutionContext ctx(2);
  std::atomic<int> n{0};
  ctx.parallel_for(4, [&](std::size_t) { ctx.parallel_for(10, [&](std::size_t) { n++; }); });
  EXPECT_EQ(n.load(), 40);
}

}  // namespace rcnav
