// Procedural textures and a tiny bitmap font for the synthetic apartments.
// Everything is a pure function of its arguments (deterministic per seed).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace agnav::ingest::synth {

using Rgb = std::array<uint8_t, 3>;

struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  // 3 bytes a pixel, rows top to bottom
  void Set(int x, int y, Rgb c);
};

// splitmix64: small, fast, and identical on every platform (unlike std::
// distributions, whose output is implementation-defined).
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t Next();
  double Uniform();                      // [0, 1)
  double Uniform(double lo, double hi);  // [lo, hi)
  int UniformInt(int lo, int hi);        // [lo, hi] inclusive
  bool Chance(double p) { return Uniform() < p; }

 private:
  uint64_t state_;
};

// Smooth value noise in [0, 1], periodic with `period` cells (tileable).
double ValueNoise(uint64_t seed, double x, double y, int period);

Image WoodTexture(uint64_t seed, Rgb base, int size = 256);
Image TileTexture(uint64_t seed, Rgb tile, Rgb grout, int tiles, int size = 256);
Image CarpetTexture(uint64_t seed, Rgb base, int size = 128);
Image PaintTexture(uint64_t seed, Rgb base, int size = 128);
Image FabricTexture(uint64_t seed, Rgb base, int size = 128);

// A sign plate: `text` in upper-case letters, digits, space, '-', and '<' / '>'
// drawn as arrows; dark text on a light plate with a border. 4:1 aspect.
Image SignTexture(const std::string& text, Rgb fg, Rgb bg, int width = 512, int height = 128);

// Encodes as PNG (deterministic).
std::vector<uint8_t> ToPng(const Image& image);

}  // namespace agnav::ingest::synth
