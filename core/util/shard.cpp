#include "util/shard.h"

#include "util/errors.h"

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <numeric>

namespace hyperservo {

std::pair<int, int> Shard::range(int total) const {
  const auto bound = [&](int shard) { return static_cast<int>(static_cast<std::int64_t>(total) * shard / count); };
  return {bound(index), bound(index + 1)};
}

std::string Shard::text() const { return std::to_string(index) + "/" + std::to_string(count); }

Shard Shard::parse(const std::string& text, const std::string& field) {
  const auto fail = [&] {
    throw InputError(field + ": expected I/N with 0 <= I < N (shard I of N, counted from 0), got \"" + text + "\"");
  };
  const std::size_t slash = text.find('/');
  if (slash == std::string::npos || slash == 0 || slash + 1 >= text.size()) fail();
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (i != slash && (text[i] < '0' || text[i] > '9')) fail();
  }
  if (slash > 7 || text.size() - slash - 1 > 7) fail();  // at most 9,999,999 shards
  Shard shard;
  shard.index = std::atoi(text.substr(0, slash).c_str());
  shard.count = std::atoi(text.substr(slash + 1).c_str());
  if (shard.count < 1 || shard.index >= shard.count) fail();
  return shard;
}

std::vector<std::size_t> completeShardOrder(const std::vector<std::pair<Shard, std::string>>& shards) {
  if (shards.empty()) throw InputError("merge: no shard folders given");
  std::vector<std::size_t> order(shards.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t lhs, std::size_t rhs) { return shards[lhs].first.index < shards[rhs].first.index; });
  const auto& [first, firstDir] = shards[order.front()];
  const int count = first.count;
  for (std::size_t i = 1; i < order.size(); ++i) {
    const auto& [shard, dir] = shards[order[i]];
    if (shard.count != count)
      throw InputError(dir + ": shard " + shard.text() + " is of a run split in " + std::to_string(shard.count) + ", " +
                       firstDir + "'s in " + std::to_string(count));
    const auto& [before, beforeDir] = shards[order[i - 1]];
    if (shard.index == before.index)
      throw InputError("merge: shard " + shard.text() + " given twice (" + beforeDir + ", " + dir + ")");
  }
  for (int index = 0, at = 0; index < count; ++index) {
    if (at < static_cast<int>(order.size()) && shards[order[static_cast<std::size_t>(at)]].first.index == index)
      ++at;
    else
      throw InputError("merge: shard " + std::to_string(index) + "/" + std::to_string(count) +
                       " is missing; give every shard of the run");
  }
  return order;
}

}  // namespace hyperservo
