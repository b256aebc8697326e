#pragma once
// A portable random stream (splitmix64), so episodes, scenes and augmentation
// do not depend on the standard library's distributions, which differ between
// implementations.
//
//   SeededRandom random(streamSeed(seed, episode, purpose));
//   double x = random.uniform(-1, 1);

#include <cstdint>

namespace hyperservo {

class SeededRandom {
 public:
  explicit SeededRandom(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next();
  double uniform(double lo, double hi);  // [lo, hi)
  double gaussian();                     // standard normal (Box-Muller)

 private:
  std::uint64_t state_;
};

// Seed of an independent stream for one episode (or image) and one purpose.
std::uint64_t streamSeed(std::uint64_t seed, std::uint64_t index, std::uint64_t purpose);

}  // namespace hyperservo
