#pragma once
// FNV-1a, 64 bit: a portable, stable hash for checksums and data splits.

#include <cstddef>
#include <cstdint>

namespace hyperservo {

inline std::uint64_t fnv1a(const char* data, std::size_t size) {
  std::uint64_t hash = 0xcbf29ce484222325ULL;
  for (std::size_t i = 0; i < size; ++i) {
    hash ^= static_cast<unsigned char>(data[i]);
    hash *= 0x100000001b3ULL;
  }
  return hash;
}

}  // namespace hyperservo
