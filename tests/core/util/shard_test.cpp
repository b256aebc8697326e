// core/util/shard.h: shard I of N of a run's items.
#include "util/shard.h"

#include "util/errors.h"

#include <gtest/gtest.h>

#include <vector>

namespace hyperservo {
namespace {

TEST(Shard, TheShardsOfARunCoverEachItemOnceInOrder) {
  for (int total : {0, 1, 7, 500, 501}) {
    for (int count : {1, 2, 3, 8, 13}) {
      std::vector<int> seen(static_cast<std::size_t>(total), 0);
      int next = 0;
      for (int index = 0; index < count; ++index) {
        const auto [first, last] = Shard{index, count}.range(total);
        EXPECT_EQ(first, next) << total << " " << index << "/" << count;
        EXPECT_LE(last - first, total / count + 1);
        for (int i = first; i < last; ++i) ++seen[static_cast<std::size_t>(i)];
        next = last;
      }
      EXPECT_EQ(next, total);
      for (int s : seen) EXPECT_EQ(s, 1);
    }
  }
}

TEST(Shard, ParsesIOfNAndRefusesAnythingElse) {
  const Shard s = Shard::parse("2/8");
  EXPECT_EQ(s.index, 2);
  EXPECT_EQ(s.count, 8);
  EXPECT_EQ(s.text(), "2/8");
  EXPECT_TRUE(Shard::parse("0/1").whole());
  for (const char* bad : {"", "3", "8/8", "9/8", "-1/8", "1/0", "a/2", "1/2/3", "/2", "1/", " 1/2", "1/99999999"}) {
    try {
      Shard::parse(bad, "--shard");
      ADD_FAILURE() << "accepted \"" << bad << "\"";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("--shard: expected I/N"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace hyperservo
