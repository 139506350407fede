#include "store/zstd_codec.h"

#include <zstd.h>

#include <memory>

namespace agnav::store {

std::string ZstdCompress(std::span<const uint8_t> data, int level) {
  std::string out(ZSTD_compressBound(data.size()), '\0');
  size_t n = ZSTD_compress(out.data(), out.size(), data.data(), data.size(), level);
  CHECK(!ZSTD_isError(n));
  out.resize(n);
  return out;
}

Status ZstdDecompress(std::span<const uint8_t> compressed, std::span<uint8_t> out) {
  // One context per thread: creating one per call costs more than a small section.
  thread_local std::unique_ptr<ZSTD_DCtx, size_t (*)(ZSTD_DCtx*)> ctx(ZSTD_createDCtx(),
                                                                      ZSTD_freeDCtx);
  size_t n =
      ZSTD_decompressDCtx(ctx.get(), out.data(), out.size(), compressed.data(), compressed.size());
  if (ZSTD_isError(n)) return Status::Corruption(std::string("zstd: ") + ZSTD_getErrorName(n));
  if (n != out.size()) {
    return Status::Corruption("zstd: decompressed " + std::to_string(n) + " bytes, expected " +
                              std::to_string(out.size()));
  }
  return Status::Ok();
}

}  // namespace agnav::store
