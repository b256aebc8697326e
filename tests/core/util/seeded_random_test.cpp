// seeded_random.cpp: a portable random stream, the same on every machine, and
// independent streams per episode and purpose.
#include "util/seeded_random.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

namespace hyperservo {
namespace {

TEST(SeededRandom, IsPortableAndUniform) {
  SeededRandom r(1);
  // splitmix64's published first output for seed 1.
  EXPECT_EQ(r.next(), 0x910a2dec89025cc1ULL);
  SeededRandom u(9);
  double sum = 0, sumSq = 0;
  for (int i = 0; i < 100000; ++i) {
    const double x = u.uniform(-1, 1);
    ASSERT_GE(x, -1.0);
    ASSERT_LT(x, 1.0);
    sum += x;
    sumSq += x * x;
  }
  EXPECT_NEAR(sum / 100000, 0.0, 0.01);
  EXPECT_NEAR(sumSq / 100000, 1.0 / 3.0, 0.01);
  SeededRandom g(4);
  double gs = 0, gs2 = 0;
  for (int i = 0; i < 100000; ++i) {
    const double x = g.gaussian();
    gs += x;
    gs2 += x * x;
  }
  EXPECT_NEAR(gs / 100000, 0.0, 0.02);
  EXPECT_NEAR(gs2 / 100000, 1.0, 0.02);
}

TEST(SeededRandom, TheSameSeedGivesTheSameStream) {
  SeededRandom a(42), b(42), c(43);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const std::uint64_t x = a.next();
    EXPECT_EQ(x, b.next());
    differs = differs || x != c.next();
  }
  EXPECT_TRUE(differs);
}

TEST(SeededRandom, UniformStaysInItsHalfOpenRangeAndGaussianHasUnitSpread) {
  SeededRandom random(7);
  double sum = 0, squares = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double u = random.uniform(-2.0, 3.0);
    EXPECT_GE(u, -2.0);
    EXPECT_LT(u, 3.0);
    const double g = random.gaussian();
    sum += g;
    squares += g * g;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.03);
  EXPECT_NEAR(std::sqrt(squares / n), 1.0, 0.03);
}

TEST(SeededRandom, StreamSeedsDifferByIndexAndPurpose) {
  std::set<std::uint64_t> seeds;
  for (std::uint64_t index = 0; index < 50; ++index)
    for (std::uint64_t purpose : {31u, 41u, 59u}) seeds.insert(streamSeed(1, index, purpose));
  EXPECT_EQ(seeds.size(), 150u);
  EXPECT_EQ(streamSeed(1, 3, 41), streamSeed(1, 3, 41));
  EXPECT_NE(streamSeed(1, 3, 41), streamSeed(2, 3, 41));
}

}  // namespace
}  // namespace hyperservo
