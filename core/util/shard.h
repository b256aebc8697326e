#pragma once
// One part of a run split over processes or cluster jobs: shard I of N takes
// the I-th of N contiguous blocks of the run's items (episodes, images), so
// the N shards cover every item exactly once and `merge` can put them back
// in order.
//
//   const Shard shard = Shard::parse("2/8");   // the third of 8
//   const auto [begin, end] = shard.range(500); // episodes 125..187

#include <string>
#include <utility>
#include <vector>

namespace hyperservo {

struct Shard {
  int index = 0;  // 0 <= index < count
  int count = 1;
  bool whole() const { return count == 1; }
  // Items [first, second) of `total`; an empty range when total < count.
  std::pair<int, int> range(int total) const;
  std::string text() const;  // "I/N"
  // "I/N" with 0 <= I < N; throws InputError naming `field` and the value otherwise.
  static Shard parse(const std::string& text, const std::string& field = "shard");
};

// For `merge`: the order that puts `shards` (each with the folder it was read
// from) in index order, once they are checked to be shards 0..N-1 of one
// split, each given once. Throws InputError naming the folders otherwise.
std::vector<std::size_t> completeShardOrder(const std::vector<std::pair<Shard, std::string>>& shards);

}  // namespace hyperservo
