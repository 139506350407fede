// SHA-256 (OpenSSL EVP), hex-encoded. Used for source identity at ingest,
// run identity and response-cache keys.
//
// Thread safety: Sha256 objects are one per thread; the free functions are safe.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "base/status.h"

namespace agnav {

class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;

  void Update(const void* data, size_t size);
  void Update(std::string_view s) { Update(s.data(), s.size()); }
  // Lower-case hex of the digest; the object may not be updated afterwards.
  std::string FinishHex();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

std::string Sha256Hex(std::string_view data);
std::string Sha256Hex(std::span<const uint8_t> data);
// Streams the file through SHA-256; error names the file.
Result<std::string> Sha256File(const std::string& path);

}  // namespace agnav
