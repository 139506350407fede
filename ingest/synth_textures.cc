#include "ingest/synth_textures.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "base/png.h"

namespace agnav::ingest::synth {
namespace {

uint64_t Mix(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

double Hash01(uint64_t seed, int64_t x, int64_t y) {
  uint64_t h = Mix(seed ^ Mix(static_cast<uint64_t>(x) * 0x9E3779B97F4A7C15ULL ^
                              Mix(static_cast<uint64_t>(y) + 0x632BE59BD9B4E019ULL)));
  return (h >> 11) * (1.0 / 9007199254740992.0);
}

double Fractal(uint64_t seed, double x, double y, int period, int octaves) {
  double sum = 0, amp = 0.5, norm = 0;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * ValueNoise(seed + o, x, y, period);
    norm += amp;
    x *= 2;
    y *= 2;
    period *= 2;
    amp *= 0.5;
  }
  return sum / norm;
}

uint8_t Clamp8(double v) { return static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L)); }

Rgb Scale(Rgb c, double f) { return {Clamp8(c[0] * f), Clamp8(c[1] * f), Clamp8(c[2] * f)}; }

// 5x7 glyphs, one byte a row, bit 4 = leftmost column.
const std::map<char, std::array<uint8_t, 7>>& Font() {
  static const std::map<char, std::array<uint8_t, 7>> kFont = {
      {'A', {0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}},
      {'B', {0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E}},
      {'C', {0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E}},
      {'D', {0x1E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1E}},
      {'E', {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F}},
      {'F', {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10}},
      {'G', {0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F}},
      {'H', {0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}},
      {'I', {0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E}},
      {'J', {0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C}},
      {'K', {0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11}},
      {'L', {0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F}},
      {'M', {0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11}},
      {'N', {0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11}},
      {'O', {0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}},
      {'P', {0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10}},
      {'Q', {0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D}},
      {'R', {0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11}},
      {'S', {0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E}},
      {'T', {0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04}},
      {'U', {0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}},
      {'V', {0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04}},
      {'W', {0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A}},
      {'X', {0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11}},
      {'Y', {0x11, 0x11, 0x0A, 0x04, 0x04, 0x04, 0x04}},
      {'Z', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F}},
      {'0', {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E}},
      {'1', {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E}},
      {'2', {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F}},
      {'3', {0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E}},
      {'4', {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02}},
      {'5', {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E}},
      {'6', {0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E}},
      {'7', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08}},
      {'8', {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E}},
      {'9', {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C}},
      {'-', {0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00}},
      {' ', {0, 0, 0, 0, 0, 0, 0}},
      {'<', {0x00, 0x04, 0x08, 0x1F, 0x08, 0x04, 0x00}},
      {'>', {0x00, 0x04, 0x02, 0x1F, 0x02, 0x04, 0x00}},
  };
  return kFont;
}

// An image whose every pixel is shade(x, y).
template <typename Shade>
Image Fill(int size, Shade shade) {
  Image img{size, size, std::vector<uint8_t>(size_t(size) * size * 3)};
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) img.Set(x, y, shade(x, y));
  }
  return img;
}

}  // namespace

void Image::Set(int x, int y, Rgb c) {
  if (x < 0 || y < 0 || x >= width || y >= height) return;
  uint8_t* p = &rgb[3 * (size_t(y) * width + x)];
  p[0] = c[0];
  p[1] = c[1];
  p[2] = c[2];
}

uint64_t Rng::Next() {
  state_ += 0x9E3779B97F4A7C15ULL;
  return Mix(state_);
}
double Rng::Uniform() { return (Next() >> 11) * (1.0 / 9007199254740992.0); }
double Rng::Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
int Rng::UniformInt(int lo, int hi) {
  return lo + static_cast<int>(Next() % static_cast<uint64_t>(hi - lo + 1));
}

double ValueNoise(uint64_t seed, double x, double y, int period) {
  double fx = std::floor(x), fy = std::floor(y);
  double tx = x - fx, ty = y - fy;
  tx = tx * tx * (3 - 2 * tx);
  ty = ty * ty * (3 - 2 * ty);
  auto wrap = [period](int64_t v) { return ((v % period) + period) % period; };
  int64_t x0 = wrap(int64_t(fx)), y0 = wrap(int64_t(fy));
  int64_t x1 = wrap(x0 + 1), y1 = wrap(y0 + 1);
  double a = Hash01(seed, x0, y0), b = Hash01(seed, x1, y0);
  double c = Hash01(seed, x0, y1), d = Hash01(seed, x1, y1);
  return (a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty;
}

Image WoodTexture(uint64_t seed, Rgb base, int size) {
  const int planks = 4;
  return Fill(size, [&](int x, int y) {
    double u = double(x) / size, v = double(y) / size;
    int plank = static_cast<int>(v * planks);
    double grain = Fractal(seed + plank * 17, u * 4, v * 32, 4, 3);
    double ring = 0.5 + 0.5 * std::sin((u * 12 + grain * 6 + plank * 1.7) * 3.14159);
    double f = 0.78 + 0.22 * ring + 0.08 * (Hash01(seed, plank, 7) - 0.5);
    bool seam = (y % (size / planks)) == 0;
    return seam ? Scale(base, 0.45) : Scale(base, f);
  });
}

Image TileTexture(uint64_t seed, Rgb tile, Rgb grout, int tiles, int size) {
  int cell = size / tiles;
  return Fill(size, [&](int x, int y) {
    bool line = (x % cell) < 2 || (y % cell) < 2;
    double n = Fractal(seed, double(x) / size * 8, double(y) / size * 8, 8, 2);
    double shade = 0.92 + 0.1 * Hash01(seed, x / cell, y / cell) + 0.06 * (n - 0.5);
    return line ? grout : Scale(tile, shade);
  });
}

Image CarpetTexture(uint64_t seed, Rgb base, int size) {
  return Fill(size, [&](int x, int y) {
    double n = Fractal(seed, double(x) / size * 16, double(y) / size * 16, 16, 3);
    double speck = Hash01(seed + 99, x, y);
    return Scale(base, 0.8 + 0.3 * n + 0.12 * (speck - 0.5));
  });
}

Image PaintTexture(uint64_t seed, Rgb base, int size) {
  return Fill(size, [&](int x, int y) {
    return Scale(base,
                 0.94 + 0.08 * Fractal(seed, double(x) / size * 4, double(y) / size * 4, 4, 3));
  });
}

Image FabricTexture(uint64_t seed, Rgb base, int size) {
  return Fill(size, [&](int x, int y) {
    double weave = ((x / 2 + y / 2) % 2) ? 1.0 : 0.9;
    double n = Fractal(seed, double(x) / size * 8, double(y) / size * 8, 8, 2);
    return Scale(base, weave * (0.85 + 0.2 * n));
  });
}

Image SignTexture(const std::string& text, Rgb fg, Rgb bg, int width, int height) {
  Image img{width, height, std::vector<uint8_t>(size_t(width) * height * 3)};
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      int border = std::min({x, y, width - 1 - x, height - 1 - y});
      img.Set(x, y, (border >= 4 && border < 8) ? fg : bg);
    }
  }
  const auto& font = Font();
  const int cols = static_cast<int>(text.size());
  if (cols == 0) return img;
  // Glyph cell is 6x9 font pixels (5x7 plus spacing); pick the largest scale that fits.
  int scale = std::max(1, std::min((width - 24) / (6 * cols), (height - 24) / 9));
  int text_w = cols * 6 * scale - scale;
  int x0 = (width - text_w) / 2, y0 = (height - 7 * scale) / 2;
  for (int i = 0; i < cols; ++i) {
    char ch = static_cast<char>(std::toupper(static_cast<unsigned char>(text[i])));
    auto it = font.find(ch);
    if (it == font.end()) continue;
    for (int r = 0; r < 7; ++r) {
      for (int c = 0; c < 5; ++c) {
        if (!(it->second[r] & (0x10 >> c))) continue;
        for (int dy = 0; dy < scale; ++dy) {
          for (int dx = 0; dx < scale; ++dx) {
            img.Set(x0 + (i * 6 + c) * scale + dx, y0 + r * scale + dy, fg);
          }
        }
      }
    }
  }
  return img;
}

std::vector<uint8_t> ToPng(const Image& image) {
  auto png = EncodePng({image.width, image.height, 3, 8}, image.rgb, 9);
  CHECK(png.ok());
  return std::move(png).value();
}

}  // namespace agnav::ingest::synth
