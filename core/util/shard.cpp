#include "util/shard.h"

#include "util/errors.h"

#include <cstdint>
#include <cstdlib>

namespace hyperservo {

std::pair<int, int> Shard::range(int total) const {
  const auto bound = [&](int i) { return static_cast<int>(static_cast<std::int64_t>(total) * i / count); };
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

}  // namespace hyperservo
