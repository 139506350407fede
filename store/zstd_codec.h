// zstd compression of whole buffers (pack sections, cached blobs).
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "base/status.h"

namespace agnav::store {

std::string ZstdCompress(std::span<const uint8_t> data, int level = 3);
// Decompresses into exactly `out.size()` bytes; any other size is corruption.
Status ZstdDecompress(std::span<const uint8_t> compressed, std::span<uint8_t> out);

}  // namespace agnav::store
