#include "base/crc32.h"

#include <zlib.h>

#include <algorithm>

namespace agnav {

uint32_t Crc32(const void* data, size_t size, uint32_t seed) {
  uLong crc = seed;
  const Bytef* p = static_cast<const Bytef*>(data);
  while (size > 0) {
    uInt n = static_cast<uInt>(std::min<size_t>(size, 1u << 30));
    crc = crc32(crc, p, n);
    p += n;
    size -= n;
  }
  return static_cast<uint32_t>(crc);
}

}  // namespace agnav
