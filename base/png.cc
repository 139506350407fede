#include "base/png.h"

#include <zlib.h>

#include <cstring>

namespace agnav {
namespace {

void PutU32(std::vector<uint8_t>* out, uint32_t v) {
  out->push_back(v >> 24);
  out->push_back(v >> 16);
  out->push_back(v >> 8);
  out->push_back(v);
}

void PutChunk(std::vector<uint8_t>* out, const char type[4], const std::vector<uint8_t>& data) {
  PutU32(out, static_cast<uint32_t>(data.size()));
  size_t type_pos = out->size();
  out->insert(out->end(), type, type + 4);
  out->insert(out->end(), data.begin(), data.end());
  uLong crc = crc32(0, out->data() + type_pos, static_cast<uInt>(4 + data.size()));
  PutU32(out, static_cast<uint32_t>(crc));
}

}  // namespace

Result<std::vector<uint8_t>> EncodePng(const PngImage& h, std::span<const uint8_t> pixels,
                                       int level) {
  if (h.width <= 0 || h.height <= 0 || h.channels < 1 || h.channels > 4 ||
      (h.bit_depth != 8 && h.bit_depth != 16)) {
    return Status::InvalidArgument("EncodePng: bad image header");
  }
  size_t bytes_per_sample = h.bit_depth / 8;
  size_t row_bytes = size_t(h.width) * h.channels * bytes_per_sample;
  if (pixels.size() != row_bytes * h.height) {
    return Status::InvalidArgument("EncodePng: pixel buffer size does not match the header");
  }
  // Filter type 0 (None) on every row: simple and deterministic.
  std::vector<uint8_t> raw;
  raw.reserve((row_bytes + 1) * h.height);
  for (int y = 0; y < h.height; ++y) {
    raw.push_back(0);
    const uint8_t* row = pixels.data() + y * row_bytes;
    if (h.bit_depth == 8) {
      raw.insert(raw.end(), row, row + row_bytes);
    } else {
      for (size_t i = 0; i < row_bytes; i += 2) {
        uint16_t v;
        std::memcpy(&v, row + i, 2);
        raw.push_back(v >> 8);
        raw.push_back(v & 0xff);
      }
    }
  }
  uLongf zsize = compressBound(raw.size());
  std::vector<uint8_t> z(zsize);
  if (compress2(z.data(), &zsize, raw.data(), raw.size(), level) != Z_OK) {
    return Status::Internal("EncodePng: zlib compression failed");
  }
  z.resize(zsize);

  static const uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  static const uint8_t kColorType[5] = {0, 0, 4, 2, 6};
  std::vector<uint8_t> out(kSignature, kSignature + 8);
  std::vector<uint8_t> ihdr;
  PutU32(&ihdr, h.width);
  PutU32(&ihdr, h.height);
  ihdr.push_back(static_cast<uint8_t>(h.bit_depth));
  ihdr.push_back(kColorType[h.channels]);
  ihdr.push_back(0);  // compression
  ihdr.push_back(0);  // filter
  ihdr.push_back(0);  // interlace
  PutChunk(&out, "IHDR", ihdr);
  PutChunk(&out, "IDAT", z);
  PutChunk(&out, "IEND", {});
  return out;
}

Result<PngImage> PeekPng(std::span<const uint8_t> b) {
  static const uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (b.size() < 33 || std::memcmp(b.data(), kSignature, 8) != 0 ||
      std::memcmp(b.data() + 12, "IHDR", 4) != 0) {
    return Status::InvalidArgument("not a PNG image");
  }
  auto u32 = [&](size_t o) {
    return (uint32_t(b[o]) << 24) | (uint32_t(b[o + 1]) << 16) | (uint32_t(b[o + 2]) << 8) |
           b[o + 3];
  };
  PngImage h;
  h.width = static_cast<int>(u32(16));
  h.height = static_cast<int>(u32(20));
  h.bit_depth = b[24];
  static const int kChannels[7] = {1, 0, 3, 1, 2, 0, 4};
  h.channels = b[25] <= 6 ? kChannels[b[25]] : 0;
  return h;
}

}  // namespace agnav
