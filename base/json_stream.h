// A JSON document read from a (possibly gzipped) file as a stream, never
// held whole: the file is inflated chunk by chunk into nlohmann's SAX
// parser, and only the parts the caller asks for are built. So a file of
// gigabytes of whitespace, or a gzip bomb, costs the bytes read so far, not
// 20 times the decompressed size, and is refused once it passes the cap.
//
// The top level must be an object. For each of its keys the visitor says
// what to do with the value: skip it (parsed, nothing built), build it
// whole, or build each item of it (the elements of an array, or the members
// of an object) one at a time.
//
// Thread safety: a visitor is used by the calling thread only.
#pragma once

#include <cstdint>
#include <string>

#include "base/config.h"
#include "base/status.h"

namespace agnav {

struct JsonStreamOptions {
  uint64_t max_bytes = uint64_t(1024) << 20;      // decompressed bytes read before refusing
  int max_depth = 64;                             // nesting of arrays and objects
  uint64_t max_token_bytes = uint64_t(16) << 20;  // one string, number or literal
  bool allow_plain = true;                        // a file that is not gzip is read as it is
  std::string max_bytes_flag = "--max-json-mb";   // named when the cap is hit
};

class JsonVisitor {
 public:
  enum class Action { kSkip, kBuild, kEachItem };
  virtual ~JsonVisitor() = default;
  // What to do with the value of top-level key `key`.
  virtual Action TopKey(const std::string& key) = 0;
  // kBuild: the whole value.
  virtual Status Value(const std::string& key, Json value) = 0;
  // kEachItem: whether item `item` (an array index or a member key) of
  // `key` is wanted (others are skipped, never built), and each one built.
  virtual bool WantItem(const std::string& /*key*/, const std::string& /*item*/) { return true; }
  virtual Status Item(const std::string& key, const std::string& item, Json value) = 0;
};

// Streams `path` through `visitor`. Errors name the file and the byte
// offset (of the text with long runs of whitespace collapsed): not JSON, not
// an object at the top, nested too deep, a token over max_token_bytes,
// larger than max_bytes once inflated, a truncated gzip stream; or the
// visitor's own error (the stream stops at it).
Status StreamJsonFile(const std::string& path, JsonVisitor* visitor,
                      const JsonStreamOptions& options = {});

}  // namespace agnav
