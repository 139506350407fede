// Minimal PNG encoder (zlib), deterministic for a given zlib: the same pixels
// give the same bytes. Used by the synthetic dataset generator (textures) and
// by the renderer (RGB and 16-bit depth images).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "base/status.h"

namespace agnav {

struct PngImage {
  int width = 0;
  int height = 0;
  int channels = 0;   // 1 gray, 2 gray+alpha, 3 RGB, 4 RGBA
  int bit_depth = 8;  // 8, or 16 (samples big-endian in the file, native uint16 here)
};

// `pixels` rows top to bottom, tightly packed: width*channels samples a row,
// uint8 for bit_depth 8, uint16 (native order) for 16.
Result<std::vector<uint8_t>> EncodePng(const PngImage& header, std::span<const uint8_t> pixels,
                                       int level = 6);

// Reads the IHDR of PNG bytes (dimensions only; no decoding).
Result<PngImage> PeekPng(std::span<const uint8_t> bytes);

}  // namespace agnav
