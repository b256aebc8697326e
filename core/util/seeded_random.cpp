#include "util/seeded_random.h"

#include <cmath>

namespace hyperservo {

std::uint64_t SeededRandom::next() {
  std::uint64_t mixed = (state_ += 0x9e3779b97f4a7c15ULL);
  mixed = (mixed ^ (mixed >> 30)) * 0xbf58476d1ce4e5b9ULL;
  mixed = (mixed ^ (mixed >> 27)) * 0x94d049bb133111ebULL;
  return mixed ^ (mixed >> 31);
}

double SeededRandom::uniform(double lo, double hi) {
  const double unit = static_cast<double>(next() >> 11) * 0x1.0p-53;  // [0, 1)
  return lo + (hi - lo) * unit;
}

double SeededRandom::gaussian() {
  constexpr double kPi = 3.14159265358979323846;
  const double u1 = 1.0 - uniform(0.0, 1.0);  // (0, 1]
  const double u2 = uniform(0.0, 1.0);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

std::uint64_t streamSeed(std::uint64_t seed, std::uint64_t index, std::uint64_t purpose) {
  SeededRandom mix(seed * 0x100000001b3ULL ^ (index + 1) * 0x9e3779b97f4a7c15ULL ^ purpose);
  mix.next();
  return mix.next();
}

}  // namespace hyperservo
