// CRC-32 (zlib's polynomial), for per-section checksums of on-disk formats.
#pragma once

#include <cstddef>
#include <cstdint>

namespace agnav {

uint32_t Crc32(const void* data, size_t size, uint32_t seed = 0);

}  // namespace agnav
