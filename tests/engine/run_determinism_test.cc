// The bits of a run do not depend on the thread count nor on what else is in its batch (the
// batch size picks the kernel: rows, packed, columns, chunked).
#include "rcnav/esn/run.h"

#include <gtest/gtest.h>

#include "engine/run_fixtures.h"

namespace rcnav::esn {
namespace {

using namespace testing;  // the fixtures of run_fixtures.h

TEST(Run, ThreadCountDoesNotChangeTheBits) {
  for (Precision prec : {Precision::kDouble, Precision::kFloat}) {
    ExecutionContext one(1), two(2);
    const BatchResult a = run_fixed_batch(3, 5, prec, one);
    const BatchResult b = run_fixed_batch(3, 5, prec, two);
    for (std::size_t i = 0; i < a.outs.size(); ++i) expect_identical(a.outs[i], b.outs[i]);
  }
}

TEST(Run, RunAloneEqualsRunInsideLargerBatches) {
  // B = 1 and 2 use the rows kernel, B >= 3 the columns kernel, which groups the runs into pairs of
  // vectors plus a last single (masked) one: B = 40 is 16+16 | 8 in float, 8+8 | 8+8 | 8 in double;
  // 20 and 24 are a pair with a masked second vector (float) or a pair and a single (double)
  constexpr int kBig = 40;
  for (Precision prec : {Precision::kDouble, Precision::kFloat}) {
    ExecutionContext ctx(2);
    const BatchResult big = run_fixed_batch(2, kBig, prec, ctx);
    for (int nb : {1, 2, 3, 4, 5, 8, 9, 16, 20, 24}) {
      const BatchResult r = run_fixed_batch(2, nb, prec, ctx);
      for (int k = 0; k < 2; ++k)
        for (int b = 0; b < nb; ++b) expect_identical(r.outs[k * nb + b], big.outs[k * kBig + b]);
    }
  }
}

}  // namespace
}  // namespace rcnav::esn
